# @package _global_
# The main job: a small model on the procedural zoo, sized to finish on a 2-core laptop CPU
# in under 15 minutes.
validate_first: true
data:
  batch_size: 8
  bucket: true           # similar joint counts per batch: less padding, faster steps
model:
  net:
    d: 64
    layers: 2
    heads: 4
    ffn: 256
    recompute_ffn: false   # a 256-wide FFN: little memory to save, the time matters
  optimizer:
    lr: 5.0e-4
  scheduler:
    step_size: 200
    gamma: 0.8
trainer:
  max_steps: 600
  val_check_interval: 100
  limit_val_batches: 4
  log_every_n_steps: 10
callbacks:
  model_checkpoint:
    every_n_train_steps: 200
