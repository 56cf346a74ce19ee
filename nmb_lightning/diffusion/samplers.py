"""Stateless DDIM / DDPM steps and loops for an x0-predicting model (spec E.1, E.2).

``model(x_t, t) -> x0_hat`` with ``t`` the original timestep (B,) long tensor. Every step takes
chain indices into a :class:`NoiseSchedule`, so respaced chains work unchanged.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from .schedule import NoiseSchedule

Model = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


def predicted_noise(x_t: torch.Tensor, x0_hat: torch.Tensor, abar: float) -> torch.Tensor:
    """ε̂ = (√(1/ᾱ) x_t − x̂0) / √(1/ᾱ − 1)."""
    return (np.sqrt(1.0 / abar) * x_t - x0_hat) / np.sqrt(1.0 / abar - 1.0)


def ddim_step(
    x_t: torch.Tensor,
    x0_hat: torch.Tensor,
    sched: NoiseSchedule,
    i: int,
    eta: float = 0.0,
    noise: torch.Tensor | None = None,
) -> torch.Tensor:
    """x_{i-1} from x_i (chain index i); η = 0 is deterministic. At i = 0 returns x̂0."""
    a = sched.alphas_cumprod
    a_t, a_prev = a[i], (a[i - 1] if i > 0 else 1.0)
    eps = predicted_noise(x_t, x0_hat, a_t)
    sigma = eta * np.sqrt((1 - a_prev) / (1 - a_t)) * np.sqrt(1 - a_t / a_prev)
    out = np.sqrt(a_prev) * x0_hat + np.sqrt(max(1 - a_prev - sigma**2, 0.0)) * eps
    if sigma > 0 and i > 0:
        out = out + sigma * (noise if noise is not None else torch.randn_like(x_t))
    return out


def ddim_invert_step(
    x_t: torch.Tensor, x0_hat: torch.Tensor, sched: NoiseSchedule, i: int
) -> torch.Tensor:
    """x_{i+1} from x_i along the deterministic DDIM ODE; past the last step ᾱ_next = 0, so the
    final result is the predicted noise (spec E.2)."""
    a = sched.alphas_cumprod
    a_next = a[i + 1] if i + 1 < sched.num_steps else 0.0
    eps = predicted_noise(x_t, x0_hat, a[i])
    return np.sqrt(a_next) * x0_hat + np.sqrt(1 - a_next) * eps


def ddpm_step(
    x_t: torch.Tensor,
    x0_hat: torch.Tensor,
    sched: NoiseSchedule,
    i: int,
    noise: torch.Tensor | None = None,
) -> torch.Tensor:
    """Ancestral step with the posterior mean and clipped variance; no noise at i = 0."""
    a, a_prev, b = sched.alphas_cumprod[i], sched.alphas_cumprod_prev[i], sched.betas[i]
    c0 = b * np.sqrt(a_prev) / (1 - a)
    ct = (1 - a_prev) * np.sqrt(1 - b) / (1 - a)
    mean = c0 * x0_hat + ct * x_t
    if i == 0:
        return mean
    var = sched.posterior_variance[i]
    return mean + np.sqrt(var) * (noise if noise is not None else torch.randn_like(x_t))


def _t(sched: NoiseSchedule, i: int, x: torch.Tensor) -> torch.Tensor:
    return torch.full((x.shape[0],), int(sched.timesteps[i]), dtype=torch.long, device=x.device)


def _randn(x: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
    """Noise like ``x`` from ``generator`` on the generator's own device (a CPU generator gives
    the same draws whichever device the model runs on)."""
    dev = generator.device if generator is not None else x.device
    return torch.randn(x.shape, generator=generator, device=dev, dtype=x.dtype).to(x.device)


def ddim_sample_loop(
    model: Model,
    x_T: torch.Tensor,
    sched: NoiseSchedule,
    eta: float = 0.0,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    x = x_T
    for i in reversed(range(sched.num_steps)):
        x0_hat = model(x, _t(sched, i, x))
        noise = _randn(x, generator) if eta > 0 else None
        x = ddim_step(x, x0_hat, sched, i, eta, noise)
    return x


def ddim_invert_loop(model: Model, x0: torch.Tensor, sched: NoiseSchedule) -> torch.Tensor:
    x = x0
    for i in range(sched.num_steps):
        x = ddim_invert_step(x, model(x, _t(sched, i, x)), sched, i)
    return x


def ddpm_sample_loop(
    model: Model,
    x_T: torch.Tensor,
    sched: NoiseSchedule,
    generator: torch.Generator | None = None,
    noise_fn: Callable[[torch.Tensor], torch.Tensor] | None = None,
) -> torch.Tensor:
    """``noise_fn(x)``, when given, draws each step's noise (batched blends draw per job)."""
    x = x_T
    for i in reversed(range(sched.num_steps)):
        noise = noise_fn(x) if noise_fn is not None else _randn(x, generator)
        x = ddpm_step(x, model(x, _t(sched, i, x)), sched, i, noise)
    return x


__all__ = [
    "ddim_invert_loop",
    "ddim_invert_step",
    "ddim_sample_loop",
    "ddim_step",
    "ddpm_sample_loop",
    "ddpm_step",
    "predicted_noise",
]
