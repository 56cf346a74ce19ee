# @package _global_
# The CPU recipe (reports/recipe_zoo.md, reports/zoo_base/): the quickstart's small model trained
# ~8x longer on the procedural zoo, with the recipe search's one clear choice: a warm-up +
# cosine learning-rate schedule at 1e-3 (best val/loss and FID at 700 steps; a long run also
# needs a decay matched to its length). EMA, dropout 0 and a low-t timestep share did not move
# the blend metrics beyond their noise there and are left out.
# About 50 minutes on a 2-core laptop CPU (0.57 s a step measured; 10k steps would take ~95):
#   python -m nmb_lightning.train experiment=zoo_base
#   python -m nmb_lightning.commands.curve <run dir> --fractions 0.1,0.25,0.5,1
validate_first: true
data:
  batch_size: 8
  bucket: true
model:
  net:
    d: 64
    layers: 2
    heads: 4
    ffn: 256
    recompute_ffn: false   # a 256-wide FFN: little memory to save, the time matters
  optimizer:
    lr: 1.0e-3
  scheduler:
    kind: cosine
    warmup_steps: 200
    min_lr_ratio: 0.02
trainer:
  max_steps: 5000
  val_check_interval: 500
  limit_val_batches: 4
  log_every_n_steps: 50
callbacks:
  model_checkpoint:
    every_n_train_steps: 250
