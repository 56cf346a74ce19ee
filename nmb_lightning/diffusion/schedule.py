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

    return np.array(
        [min(1 - abar((i + 1) / steps) / abar(i / steps), max_beta) for i in range(steps)],
        dtype=np.float64,
    )


def ddim_spacing(total: int, steps: int) -> np.ndarray:
    """``range(0, total, k)`` for the stride k that yields exactly ``steps`` indices."""
    if steps == total:
        return np.arange(total)
    counts = {len(range(0, total, k)): k for k in range(total - 1, 0, -1)}
    if steps not in counts:
        valid = ", ".join(str(n) for n in sorted(counts))
        raise ValueError(
            f"steps={steps}: no stride of {total} gives exactly {steps} steps "
            f"(DDIM spacing allows {valid}); use spacing=even for any count"
        )
    return np.arange(0, total, counts[steps])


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

    def respaced(self, steps: int, spacing: str = "ddim") -> NoiseSchedule:
        """A chain of ``steps`` of the original timesteps, betas recomputed so ᾱ at each kept
        step is unchanged.

        ``spacing``: ``ddim`` (the reference's "ddimN": every k-th step from 0, k the stride
        that gives exactly N steps; 20 of 100 keeps 0, 5, …, 95) or ``even`` (rounded
        ``linspace(0, T-1, N)``, the reference's section spacing, which includes T-1).
        """
        if not 1 <= steps <= self.num_steps:
            raise ValueError(f"respaced steps must be in [1, {self.num_steps}], got {steps}")
        if spacing == "ddim":
            keep = ddim_spacing(self.num_steps, steps)
        elif spacing == "even":
            keep = np.unique(np.round(np.linspace(0, self.num_steps - 1, steps)).astype(int))
        else:
            raise ValueError(f"spacing must be 'ddim' or 'even', got {spacing!r}")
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
        return (
            self.gather(np.sqrt(a), index, x0) * x0 + self.gather(np.sqrt(1 - a), index, x0) * noise
        )
