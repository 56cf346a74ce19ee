# @package _global_
# The main job: a small model on the procedural zoo, sized to finish on a 2-core laptop CPU
# in under 15 minutes.
data:
  batch_size: 8
model:
  net:
    d: 64
    layers: 2
    heads: 4
    ffn: 256
  optimizer:
    lr: 5.0e-4
  scheduler:
    step_size: 1000
    gamma: 0.9
trainer:
  max_steps: 1500
  val_check_interval: 250
  limit_val_batches: 10
  log_every_n_steps: 25
callbacks:
  model_checkpoint:
    every_n_train_steps: 500
