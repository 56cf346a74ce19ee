# @package _global_
# Feature ablation: +ablation=wo_vel
model:
  net:
    ablation: wo_vel
