"""Per-frame spherical interpolation of starting noise (spec E.5)."""

from __future__ import annotations

import torch

PARALLEL = 0.9995


def slerp(v0: torch.Tensor, v1: torch.Tensor, alpha: torch.Tensor) -> torch.Tensor:
    """SLERP of (N, D) vectors row by row with weights ``alpha`` (N,); LERP where the two are
    nearly parallel."""
    a = alpha.to(v0.dtype)[:, None]
    cos = ((v0 * v1).sum(-1) / (v0.norm(dim=-1) * v1.norm(dim=-1) + 1e-9)).clamp(-1, 1)
    theta = torch.arccos(cos)[:, None]
    sin = torch.sin(theta) + 1e-9
    out = torch.sin((1 - a) * theta) / sin * v0 + torch.sin(a * theta) / sin * v1
    lerp = (1 - a) * v0 + a * v1
    return torch.where((cos > PARALLEL)[:, None], lerp, out)
