"""Gaussian diffusion with x0 prediction: a cosine schedule and small stateless samplers."""

from .losses import diffusion_loss, geodesic_loss, masked_mse
from .samplers import (
    ddim_invert_loop,
    ddim_invert_step,
    ddim_sample_loop,
    ddim_step,
    ddpm_sample_loop,
    ddpm_step,
    predicted_noise,
)
from .schedule import NoiseSchedule, cosine_betas

__all__ = [
    "NoiseSchedule",
    "cosine_betas",
    "ddim_invert_loop",
    "ddim_invert_step",
    "ddim_sample_loop",
    "ddim_step",
    "ddpm_sample_loop",
    "ddpm_step",
    "diffusion_loss",
    "geodesic_loss",
    "masked_mse",
    "predicted_noise",
]
