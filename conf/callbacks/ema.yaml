# Default callbacks plus an exponential moving average of the weights, used for validation and
# saved in checkpoints (add with callbacks=ema). The decay warms up as min(decay, (1+n)/(10+n)),
# so short runs do not average in their untrained first weights (nmb_lightning/lit/ema.py).
defaults:
  - default
ema:
  _target_: nmb_lightning.lit.ema.WarmupEMA
  decay: 0.999
