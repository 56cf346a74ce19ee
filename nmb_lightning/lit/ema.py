"""EMA of the weights with the usual warm-up of the decay, so it suits runs of any length.

Lightning's ``EMAWeightAveraging`` uses a fixed decay: with 0.999 a 1000-step CPU run's average
still carries ~37 % of its first, untrained weights. Here the n-th update uses
``min(decay, (1 + n) / (10 + n))`` (the warm-up of common diffusion EMA implementations), so
early updates follow the weights closely and the full decay applies once n ≫ 1/(1 − decay).
"""

from __future__ import annotations

from functools import partial
from typing import Any

import torch
from lightning.pytorch.callbacks import EMAWeightAveraging


def _warmup_ema(
    averaged: torch.Tensor, current: torch.Tensor, num_averaged: torch.Tensor, decay: float
) -> torch.Tensor:
    if not averaged.is_floating_point():
        # integer buffers (the embedders' feature-slot indices) are constants: an average cast
        # back to int can truncate 7 to 6 (float rounding) and scramble the features
        return current
    n = float(num_averaged)
    d = min(decay, (1.0 + n) / (10.0 + n))
    return averaged * d + current * (1.0 - d)


class WarmupEMA(EMAWeightAveraging):
    """``EMAWeightAveraging`` whose decay ramps up to ``decay`` over the first updates."""

    def __init__(self, decay: float = 0.999, **kwargs: Any) -> None:
        if not 0.0 <= decay < 1.0:
            raise ValueError(f"ema decay must be in [0, 1), got {decay}")
        super().__init__(decay=decay, **kwargs)
        self._kwargs["avg_fn"] = partial(_warmup_ema, decay=decay)
