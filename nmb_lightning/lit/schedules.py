"""Learning-rate schedules, stepped per optimiser step.

``step`` is the released code's StepLR. ``cosine`` (linear warm-up, then a half cosine down to
``min_lr_ratio`` of the base rate at ``total_steps``) is the CPU recipe's: short runs end at a
low rate instead of wherever a step decay happens to be, which measured smoother blends
(reports/recipe_zoo.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch.optim.lr_scheduler import LambdaLR, LRScheduler, StepLR

KINDS = ("step", "cosine")


@dataclass(frozen=True)
class _WarmupCosine:
    """The multiplier of the base rate at a step (a class, so a scheduler pickles)."""

    warmup_steps: int
    total_steps: int
    min_lr_ratio: float

    def __call__(self, step: int) -> float:
        if step < self.warmup_steps:
            return (step + 1) / self.warmup_steps
        span = max(self.total_steps - self.warmup_steps, 1)
        progress = min((step - self.warmup_steps) / span, 1.0)
        return self.min_lr_ratio + (1 - self.min_lr_ratio) * 0.5 * (
            1 + math.cos(math.pi * progress)
        )


def lr_schedule(
    optimizer: torch.optim.Optimizer,
    kind: str = "step",
    step_size: int = 10000,
    gamma: float = 0.99,
    warmup_steps: int = 0,
    total_steps: int | None = None,
    min_lr_ratio: float = 0.0,
) -> LRScheduler:
    """``kind=step``: ×``gamma`` every ``step_size`` steps; ``kind=cosine``: warm-up over
    ``warmup_steps``, cosine to ``min_lr_ratio`` × the base rate at ``total_steps``."""
    if kind == "step":
        return StepLR(optimizer, step_size=step_size, gamma=gamma)
    if kind == "cosine":
        if not total_steps or total_steps <= 0:
            raise ValueError("lr schedule cosine: total_steps must be a positive step count")
        if not 0 <= warmup_steps < total_steps:
            raise ValueError(
                f"lr schedule cosine: warmup_steps={warmup_steps} must be in [0, {total_steps})"
            )
        return LambdaLR(optimizer, _WarmupCosine(warmup_steps, total_steps, min_lr_ratio))
    raise ValueError(f"lr schedule: unknown kind {kind!r} (one of {', '.join(KINDS)})")
