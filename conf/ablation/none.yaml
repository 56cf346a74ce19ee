# @package _global_
# Feature ablation: +ablation=none
model:
  net:
    ablation: none
