# @package _global_
# One training and one validation batch: python -m nmb_lightning.train debug=fdr
trainer:
  fast_dev_run: true
