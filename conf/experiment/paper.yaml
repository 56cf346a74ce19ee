# @package _global_
# The paper's setting: Truebones Zoo, batch 10, 40-frame crops, H=128, L=4, 500k steps, a GPU.
defaults:
  - override /data: truebones
  - override /trainer: gpu
data:
  batch_size: 10
  crop: 40
  augment: 0.5
  num_workers: 8
model:
  net:
    d: 128
    layers: 4
    heads: 4
    ffn: 1024
trainer:
  max_steps: 500000
  val_check_interval: 5000
callbacks:
  model_checkpoint:
    every_n_train_steps: 25000
