"""Dropout with a cheaper random mask on CPU.

``torch.nn.Dropout`` draws a Bernoulli per element, which on CPU costs several times the rest of
an FFN's element-wise work. Here the mask comes from random bytes (keep when byte >= round(256p)),
so the drop rate is p rounded to 1/256 (0.1 -> 0.1016) and the kept values are rescaled by the
exact keep rate. The bytes are drawn as 64-bit words, eight at a time (the generator's cost is
per draw, not per bit). The masked product is one pass (a multiply by the boolean mask, which
autograd saves as bytes) and the rescaling happens in place; callers that multiply next can fold
the rescaling into a smaller tensor (:func:`keep_mask`). On GPU, and inside ``torch.compile``
(where inductor fuses its own RNG), the standard kernel is used. ``python -m
nmb_lightning.bench dropout`` times it against the per-byte mask and torch's kernel.
"""

from __future__ import annotations

import torch
from torch import nn

_LOW, _HIGH = -(2**63), 2**63 - 1  # int64 random_ over (almost) all 64 bits


def random_bytes(shape: torch.Size | tuple[int, ...], device: torch.device) -> torch.Tensor:
    """Uniform uint8 tensor of ``shape`` from ceil(n/8) 64-bit draws."""
    n = 1
    for s in shape:
        n *= int(s)
    words = torch.empty((n + 7) // 8, dtype=torch.int64, device=device).random_(_LOW, _HIGH)
    return words.view(torch.uint8)[:n].view(shape)


def keep_mask(
    shape: torch.Size | tuple[int, ...], p: float, device: torch.device
) -> tuple[torch.Tensor, float]:
    """(bool keep mask with drop rate p rounded to 1/256, the matching rescale factor)."""
    threshold = int(round(p * 256))
    return random_bytes(shape, device) >= threshold, 256.0 / (256 - threshold)


def uses_torch_kernel(x: torch.Tensor) -> bool:
    return x.is_cuda or torch.compiler.is_compiling()


def fast_dropout(x: torch.Tensor, p: float, training: bool) -> torch.Tensor:
    if not training or p <= 0:
        return x
    if uses_torch_kernel(x):
        return nn.functional.dropout(x, p, True)
    keep, scale = keep_mask(x.shape, p, x.device)
    return (x * keep).mul_(scale)


class FastDropout(nn.Module):
    def __init__(self, p: float = 0.1):
        super().__init__()
        self.p = p

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return fast_dropout(x, self.p, self.training)

    def extra_repr(self) -> str:
        return f"p={self.p}"
