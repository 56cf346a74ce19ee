"""Two training-time blocks that keep fewer activations for the backward pass, same numbers.

Autograd keeps every intermediate an op needs, so the FFN's ``Linear → GELU → dropout →
Linear`` keeps both the 1024-wide GELU input and the dropped GELU output, and attention with
dropout keeps the probabilities and their dropped copy. Both copies are one cheap element-wise
pass away from what is kept anyway, so these functions keep only the GELU input (and the byte
keep mask) and the probabilities, and recompute the rest in the backward pass. On a Truebones
batch of the paper architecture the kept activations go 4.97 → 3.46 GB, 2.63 GB when the FFN's
hidden layer is recomputed too (``recompute``; ``reports/performance.md``); the recomputation
is a few element-wise passes per layer.

Forward values and gradients are bit-identical to the plain ops' (the same calls in the same
order, ``tests/model/test_lean.py``), so training takes exactly the same path.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F


class _FeedForward(torch.autograd.Function):
    """second(dropout(gelu(first(x)))), keeping x, the GELU input h (unless ``recompute``:
    then h is recomputed from x, one more matmul) and the keep mask — never the dropped
    GELU output."""

    @staticmethod
    def forward(ctx, x, w1, b1, w2, b2, keep, scale, recompute):
        h = F.linear(x, w1, b1)
        out = F.linear(_gelu_drop(h, keep, scale), w2, b2)
        ctx.save_for_backward(x, w1, b1, w2, keep, None if recompute else h)
        ctx.scale = scale
        return out

    @staticmethod
    def backward(ctx, g):
        x, w1, b1, w2, keep, h = ctx.saved_tensors
        if h is None:
            h = F.linear(x, w1, b1)
        y = _gelu_drop(h, keep, ctx.scale)
        g2 = g.reshape(-1, g.shape[-1])
        grad_w2 = g2.t().mm(y.reshape(-1, y.shape[-1]))
        grad_b2 = g2.sum(0) if ctx.needs_input_grad[4] else None
        del y
        grad_y = g.matmul(w2)
        if keep is not None:
            grad_y.mul_(keep).mul_(ctx.scale)
        grad_h = torch.ops.aten.gelu_backward(grad_y, h)
        del grad_y, h
        gh2 = grad_h.reshape(-1, grad_h.shape[-1])
        grad_w1 = gh2.t().mm(x.reshape(-1, x.shape[-1]))
        grad_b1 = gh2.sum(0) if ctx.needs_input_grad[2] else None
        grad_x = grad_h.matmul(w1)
        return grad_x, grad_w1, grad_b1, grad_w2, grad_b2, None, None, None


def _gelu_drop(h: torch.Tensor, keep: torch.Tensor | None, scale: float) -> torch.Tensor:
    y = F.gelu(h)  # dropped in place: the plain ops' values, one 1024-wide buffer fewer
    return y if keep is None else y.mul_(keep).mul_(scale)


def feed_forward(
    x: torch.Tensor,
    first: torch.nn.Linear,
    second: torch.nn.Linear,
    keep: torch.Tensor | None,
    scale: float = 1.0,
    recompute: bool = False,
) -> torch.Tensor:
    """``second(dropout(gelu(first(x))))`` with the dropout given as its bool ``keep`` mask
    and rescale (None: no dropout); ``recompute``: keep x instead of the wide GELU input."""
    return _FeedForward.apply(
        x, first.weight, first.bias, second.weight, second.bias, keep, scale, recompute
    )


class _DropoutAttention(torch.autograd.Function):
    """softmax(q kᵀ·s + mask) with dropout, times v: keeps q, k, v, the probabilities and
    the keep mask (not q·s, nor the dropped probabilities)."""

    @staticmethod
    def forward(ctx, q, k, v, mask, keep, rescale):
        s = 1.0 / math.sqrt(q.shape[-1])  # as the plain path writes it: the same bits
        scores = torch.matmul(q * s, k.transpose(-1, -2)).add_(mask)
        probs = torch.softmax(scores, dim=-1)
        out = torch.matmul(probs * keep, v).mul_(rescale)
        ctx.save_for_backward(q, k, v, probs, keep)
        ctx.rescale, ctx.mask_shape = rescale, mask.shape
        return out

    @staticmethod
    def backward(ctx, g):
        q, k, v, probs, keep = ctx.saved_tensors
        s = 1.0 / math.sqrt(q.shape[-1])
        g = g * ctx.rescale
        dropped = probs * keep
        grad_v = torch.matmul(dropped.transpose(-1, -2), g).sum_to_size(v.shape)
        del dropped
        grad_p = torch.matmul(g, v.transpose(-1, -2)).mul_(keep)
        grad_s = torch._softmax_backward_data(grad_p, probs, -1, probs.dtype)
        del grad_p
        grad_q = torch.matmul(grad_s, k).mul_(s)
        grad_k = torch.matmul(grad_s.transpose(-1, -2), q * s).sum_to_size(k.shape)
        grad_mask = grad_s.sum_to_size(ctx.mask_shape) if ctx.needs_input_grad[3] else None
        return grad_q.sum_to_size(q.shape), grad_k, grad_v, grad_mask, None, None


def dropout_attention(
    q: torch.Tensor,
    k: torch.Tensor,
    v: torch.Tensor,
    mask: torch.Tensor,
    keep: torch.Tensor,
    rescale: float,
) -> torch.Tensor:
    """softmax(q kᵀ/√d + mask) v with the probabilities dropped by the bool ``keep`` mask and
    the output rescaled by ``rescale`` (the keep rate's inverse)."""
    return _DropoutAttention.apply(q, k, v, mask, keep, rescale)
