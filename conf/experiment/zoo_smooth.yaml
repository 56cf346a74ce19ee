# @package _global_
# The CPU recipe of the shipped model (issue 26): zoo_base with the decoder's output
# preconditioned (model.net.parameterization=v: x0_hat = sqrt(abar) x_t - sqrt(1-abar) F), so
# the near-identity denoising that DDIM inversion divides by sqrt(1 - abar_0) is exact by
# construction. The loss, data, network and schedule are zoo_base's, so val/loss compares.
#   python -m nmb_lightning.train experiment=zoo_smooth
defaults:
  - zoo_base
model:
  net:
    parameterization: v
