# @package _global_
# Overfit a single batch.
trainer:
  overfit_batches: 1
  max_steps: 300
data:
  augment: 0.0
