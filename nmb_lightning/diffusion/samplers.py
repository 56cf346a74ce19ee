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


Project = Callable[[int, torch.Tensor], torch.Tensor]


def ddim_sample_loop(
    model: Model,
    x_T: torch.Tensor,
    sched: NoiseSchedule,
    eta: float = 0.0,
    generator: torch.Generator | None = None,
    project: Project | None = None,
    start: int | None = None,
) -> torch.Tensor:
    """``project(i, x)``, when given, rewrites the state after the step at chain index i
    (e.g. known frames put back, as inpainting does); i = 0 is the final, clean output.
    ``start``: the first chain index (default the last; ``x_T`` is then a state of level
    ᾱ_start, as SDEdit starts part-way)."""
    first = sched.num_steps - 1 if start is None else start
    if not 0 <= first < sched.num_steps:
        raise ValueError(f"sampling start must be in [0, {sched.num_steps}), got {first}")
    x = x_T
    for i in reversed(range(first + 1)):
        x0_hat = model(x, _t(sched, i, x))
        noise = _randn(x, generator) if eta > 0 else None
        x = ddim_step(x, x0_hat, sched, i, eta, noise)
        if project is not None:
            x = project(i, x)
    return x


def ddim_invert_loop(
    model: Model,
    x0: torch.Tensor,
    sched: NoiseSchedule,
    start: int = 0,
    states: list[torch.Tensor] | None = None,
) -> torch.Tensor:
    """x0 → its DDIM noise. ``start`` = k > 0 begins at chain index k from x_k = √ᾱ_k·x0,
    skipping the k calls below it (the t = 0 call divides the x̂0 error by √(1−ᾱ_0) ≈ 0.025).
    ``states``, when given, receives the input of every step i (level ᾱ_i, N of them; below
    ``start`` they are √ᾱ_i·x0, x0 itself at i = 0), then the final noise."""
    if not 0 <= start < sched.num_steps:
        raise ValueError(f"inversion start must be in [0, {sched.num_steps}), got {start}")
    a = sched.alphas_cumprod
    if states is not None and start > 0:
        states += [x0] + [float(np.sqrt(a[i])) * x0 for i in range(1, start)]
    x = x0 if start == 0 else float(np.sqrt(a[start])) * x0
    for i in range(start, sched.num_steps):
        if states is not None:
            states.append(x)
        x = ddim_invert_step(x, model(x, _t(sched, i, x)), sched, i)
    if states is not None:
        states.append(x)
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
