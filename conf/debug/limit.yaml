# @package _global_
trainer:
  max_steps: 20
  limit_val_batches: 2
  val_check_interval: 10
