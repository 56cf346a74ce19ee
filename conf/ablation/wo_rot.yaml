# @package _global_
# Feature ablation: +ablation=wo_rot
model:
  net:
    ablation: wo_rot
