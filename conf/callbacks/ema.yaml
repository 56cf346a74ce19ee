# Default callbacks plus an exponential moving average of the weights, used for validation and
# saved in checkpoints (add with callbacks=ema).
defaults:
  - default
ema:
  _target_: lightning.pytorch.callbacks.EMAWeightAveraging
  decay: 0.999
