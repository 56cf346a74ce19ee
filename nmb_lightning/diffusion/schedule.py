"""The noise schedule (spec D.1): cosine, T = 100, float64, with timestep respacing."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch


def cosine_betas(steps: int = 100, s: float = 0.008, max_beta: float = 0.999) -> np.ndarray:
    """β_i = min(1 − ᾱ((i+1)/T)/ᾱ(i/T), 0.999) with ᾱ(u) = cos²((u + s)/(1 + s) · π/2)."""
    def abar(u: float) -> float:
        return math.cos((u + s) / (1 + s) * math.pi / 2) ** 2

    return np.array([min(1 - abar((i + 1) / steps) / abar(i / steps), max_beta)
                     for i in range(steps)], dtype=np.float64)


@dataclass(frozen=True, eq=False)
class NoiseSchedule:
    """ᾱ and the DDPM posterior for a (possibly respaced) chain of timesteps.

    ``timesteps[i]`` is the original timestep the model sees at chain index i (the model is
    trained on the full chain; a respaced chain keeps a subset, spec E.1).
    """

    betas: np.ndarray
    timesteps: np.ndarray

    @classmethod
    def cosine(cls, steps: int = 100) -> NoiseSchedule:
        return cls(cosine_betas(steps), np.arange(steps))

    @property
    def num_steps(self) -> int:
        return len(self.betas)

    @property
    def alphas_cumprod(self) -> np.ndarray:
        return np.cumprod(1.0 - self.betas)

    @property
    def alphas_cumprod_prev(self) -> np.ndarray:
        return np.append(1.0, self.alphas_cumprod[:-1])

    @property
    def posterior_variance(self) -> np.ndarray:
        """Clipped ("fixed small") variance of q(x_{t-1} | x_t, x0); entry 0 uses entry 1."""
        a, a_prev = self.alphas_cumprod, self.alphas_cumprod_prev
        var = self.betas * (1.0 - a_prev) / (1.0 - a)
        return np.append(var[1], var[1:]) if len(var) > 1 else var

    def respaced(self, steps: int) -> NoiseSchedule:
        """A chain of ``steps`` evenly spaced timesteps (including 0 and T-1) with betas
        recomputed so ᾱ at each kept step is unchanged."""
        if not 1 <= steps <= self.num_steps:
            raise ValueError(f"respaced steps must be in [1, {self.num_steps}], got {steps}")
        keep = np.unique(np.round(np.linspace(0, self.num_steps - 1, steps)).astype(int))
        a = self.alphas_cumprod[keep]
        betas = 1.0 - a / np.append(1.0, a[:-1])
        return NoiseSchedule(betas, self.timesteps[keep])

    def gather(self, values: np.ndarray, index: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
        """values[index] as a tensor broadcastable against ``like`` (B, ...)."""
        out = torch.as_tensor(values, dtype=torch.float64, device=like.device)[index]
        return out.to(like.dtype).reshape(-1, *([1] * (like.dim() - 1)))

    def q_sample(self, x0: torch.Tensor, index: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        """x_t = √ᾱ_t x0 + √(1 − ᾱ_t) ε at chain indices ``index`` (B,)."""
        a = self.alphas_cumprod
        return self.gather(np.sqrt(a), index, x0) * x0 + self.gather(np.sqrt(1 - a), index,
                                                                     x0) * noise
