"""Dropout with a cheaper random mask on CPU.

``torch.nn.Dropout`` draws a Bernoulli per element, which on CPU costs several times the rest of
an FFN's element-wise work. Here the mask comes from random bytes (keep when byte >= round(256p)),
so the drop rate is p rounded to 1/256 (0.1 -> 0.1016) and the kept values are rescaled by the
exact keep rate; on GPU the standard kernel is used.
"""

from __future__ import annotations

import torch
from torch import nn


def fast_dropout(x: torch.Tensor, p: float, training: bool) -> torch.Tensor:
    if not training or p <= 0:
        return x
    if x.is_cuda:
        return nn.functional.dropout(x, p, True)
    threshold = int(round(p * 256))
    drop = torch.empty(x.shape, dtype=torch.uint8, device=x.device).random_() < threshold
    return x.masked_fill(drop, 0.0) * (256.0 / (256 - threshold))


class FastDropout(nn.Module):
    def __init__(self, p: float = 0.1):
        super().__init__()
        self.p = p

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return fast_dropout(x, self.p, self.training)

    def extra_repr(self) -> str:
        return f"p={self.p}"
