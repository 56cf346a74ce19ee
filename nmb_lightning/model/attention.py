"""Topology-aware spatial attention (spec C.2) and windowed temporal attention (C.3).

Both call PyTorch's fused ``scaled_dot_product_attention`` on 5-D (batch, frame|joint, head,
token, dim) tensors with an additive float mask that broadcasts over the extra axes and carries
the padding mask and, for the spatial case, the learned distance/relation biases.
Padded query rows attend to themselves so no row is fully masked (which would give NaN).

What depends only on the batch (the additive padding masks, the pairs' one-hot codes) is built
once per ``cond`` (a batch's :class:`~nmb_lightning.data.collate.Conditions`) and shared by
every layer and every sampling step (:func:`shared`); the 1/√d scaling is folded into the
small per-type tables and into q, never applied to a J×J or T×T tensor; dropout's rescaling is
applied to the attention output, not to the probabilities.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from ..data.collate import Conditions
from .dropout import FastDropout, keep_mask, uses_torch_kernel
from .lean import dropout_attention

NEG = -1e9


def shared(cond: Conditions, name: str, like: torch.Tensor, build) -> torch.Tensor:
    """``build()`` once per ``cond`` (one batch), reused by every layer and sampling step.

    Keyed by dtype, device and inference mode (a tensor made under ``inference_mode`` cannot
    be saved for a later backward), or "compiled" inside ``torch.compile``; the masks and
    codes carry no gradient.
    """
    store = cond.shared
    # torch.compile cannot trace the inference-mode query (a graph break in every layer): a
    # compiled region's entries have a key of their own, never shared with eager ones
    mode = "compiled" if torch.compiler.is_compiling() else torch.is_inference_mode_enabled()
    key = (name, like.dtype, like.device, mode)
    if key not in store:
        store[key] = build()
    return store[key]


def additive_mask(allowed: torch.Tensor, dtype: torch.dtype) -> torch.Tensor:
    """(B, N, N) bool → (B, 1, 1, N, N) float: 0 where allowed or on the diagonal, else NEG."""
    n = allowed.shape[-1]
    allowed = allowed | torch.eye(n, dtype=torch.bool, device=allowed.device)
    mask = torch.zeros(allowed.shape, device=allowed.device, dtype=dtype)
    return mask.masked_fill_(~allowed, NEG)[:, None, None]


def attend(
    q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, mask: torch.Tensor, p: float, training: bool
) -> torch.Tensor:
    """softmax(q kᵀ/√d + mask) v with dropout p on the probabilities while training.

    Without dropout this is PyTorch's fused kernel; with it, the probabilities are dropped
    with the byte mask of :mod:`.dropout` (the fused CPU path would draw a Bernoulli per
    attention weight) and the keep-rate rescaling is applied to the (smaller) output.
    """
    if not training or p <= 0:
        return _fused(q, k, v, mask)
    if uses_torch_kernel(q):
        return F.scaled_dot_product_attention(q, k, v, attn_mask=mask, dropout_p=p)
    shape = torch.broadcast_shapes((*q.shape[:-1], k.shape[-2]), mask.shape)
    keep, scale = keep_mask(shape, p, q.device)
    return dropout_attention(q, k, v, mask, keep, scale)  # keeps no dropped copy (lean.py)


def _fused(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """The fused kernel on 4-D views: with 5-D inputs PyTorch's CPU dispatcher falls back to
    its unfused path (3.7x slower for the temporal attention of a 112-frame blend).

    A mask that varies over the second axis (spatial: per frame and head) groups (batch ·
    frame, head), where q, k, v are views; a mask shared by it (temporal: per batch) groups
    (batch, joint · head), so the mask broadcasts instead of being copied per joint.
    """
    if q.dim() != 5:
        return F.scaled_dot_product_attention(q, k, v, attn_mask=mask)
    (b, a, h, n_q, dh), n_k = q.shape, k.shape[-2]
    if mask.shape[1] == 1 and mask.shape[2] == 1:
        shape, m4 = (b, a * h), mask.reshape(mask.shape[0], 1, n_q, n_k)
    else:
        shape = (b * a, h)
        m4 = mask.expand(b, a, h, n_q, n_k).reshape(b * a, h, n_q, n_k)
    out = F.scaled_dot_product_attention(
        q.reshape(*shape, n_q, dh),
        k.reshape(*shape, n_k, dh),
        v.reshape(*shape, n_k, dh),
        attn_mask=m4,
    )
    return out.view(b, a, h, n_q, dh)


class RelationTables(nn.Module):
    """E^Dq, E^Dk (distance codes) and E^Rq, E^Rk (relation codes), split per head."""

    def __init__(self, d: int, heads: int, n_dist: int = 6, n_rel: int = 6):
        super().__init__()
        self.heads, self.dh = heads, d // heads
        self.dist_q = nn.Parameter(torch.randn(n_dist, d) * 0.02)
        self.dist_k = nn.Parameter(torch.randn(n_dist, d) * 0.02)
        self.rel_q = nn.Parameter(torch.randn(n_rel, d) * 0.02)
        self.rel_k = nn.Parameter(torch.randn(n_rel, d) * 0.02)

    def per_head(self, table: torch.Tensor) -> torch.Tensor:
        return table.view(table.shape[0], self.heads, self.dh)  # (types, H, dh)


def _code_onehot(
    distances: torch.Tensor, relations: torch.Tensor, n_dist: int, n_rel: int, dtype: torch.dtype
) -> torch.Tensor:
    """(B, J, J, n_dist + n_rel): one-hot of each pair's distance code, then relation code."""
    return torch.cat([F.one_hot(distances, n_dist), F.one_hot(relations, n_rel)], -1).to(dtype)


class SpatialAttention(nn.Module):
    """Attention over the joints of each frame with distance and relation biases.

    ``bias_form``: ``"key_i"`` reproduces the reference, where the key-side bias uses the query
    joint's own key k_i; ``"standard"`` uses k_j.

    The bias Σ_types (q_i·E_type) [code_ij = type] is computed as one batched matmul of the
    per-type scores with the pairs' one-hot codes, never materialising per-head index copies.
    """

    def __init__(
        self,
        d: int,
        heads: int,
        dropout: float = 0.1,
        bias_form: str = "key_i",
        tables: RelationTables | None = None,
        n_codes: int = 6,
    ):
        super().__init__()
        if bias_form not in ("key_i", "standard"):
            raise ValueError(f"bias_form must be 'key_i' or 'standard', got {bias_form!r}")
        self.heads, self.dh, self.bias_form = heads, d // heads, bias_form
        self.qkv = nn.Linear(d, 3 * d)
        self.out = nn.Linear(d, d)
        self.drop = FastDropout(dropout)
        self.p = dropout
        self.tables = tables if tables is not None else RelationTables(d, heads, n_codes, n_codes)

    def forward(self, h: torch.Tensor, cond: Conditions) -> torch.Tensor:
        """h (B, T, J, d); cond's distances, relations (B, J, J) long, joint_mask (B, J) bool."""
        distances, relations = cond.distances, cond.relations
        joint_mask = cond.joint_mask
        b, t, j, d = h.shape
        q, k, v = self.qkv(h).view(b, t, j, 3, self.heads, self.dh).permute(3, 0, 1, 4, 2, 5)
        tab = self.tables
        n_dist, n_rel = tab.dist_q.shape[0], tab.rel_q.shape[0]
        onehot = shared(
            cond,
            f"codes{n_dist}+{n_rel}",
            h,
            lambda: _code_onehot(distances, relations, n_dist, n_rel, h.dtype),
        )
        pad = shared(
            cond,
            "spatial_mask",
            h,
            lambda: additive_mask(joint_mask[:, :, None] & joint_mask[:, None, :], h.dtype),
        )
        scale = 1.0 / math.sqrt(self.dh)  # on the (K, H, dh) tables, not on the J×J bias
        e_q = torch.cat([tab.per_head(tab.dist_q), tab.per_head(tab.rel_q)]) * scale
        e_k = torch.cat([tab.per_head(tab.dist_k), tab.per_head(tab.rel_k)]) * scale
        scores = torch.einsum("bthid,khd->bthik", q, e_q)  # (B, T, H, J, K)
        if self.bias_form == "key_i":
            scores = scores + torch.einsum("bthid,khd->bthik", k, e_k)
        bias = torch.einsum("bthik,bijk->bthij", scores, onehot)
        if self.bias_form == "standard":  # k_j · E[code_ij]
            k_scores = torch.einsum("bthjd,khd->bthjk", k, e_k)
            bias = bias + torch.einsum("bthjk,bijk->bthij", k_scores, onehot)
        attn = attend(q, k, v, bias + pad, self.p, self.training)
        attn = attn.permute(0, 1, 3, 2, 4).reshape(b, t, j, d)  # (B, T, J, H·dh)
        return self.drop(self.out(attn))


class TemporalAttention(nn.Module):
    """Attention over the frames of each joint under the windowed mask (T-pose token at 0)."""

    def __init__(self, d: int, heads: int, dropout: float = 0.1):
        super().__init__()
        self.heads, self.dh = heads, d // heads
        self.qkv = nn.Linear(d, 3 * d)
        self.out = nn.Linear(d, d)
        self.drop = FastDropout(dropout)
        self.p = dropout

    def forward(self, h: torch.Tensor, cond: Conditions) -> torch.Tensor:
        """h (B, T, J, d); cond's temporal_mask (B, T, T) bool (True = may attend)."""
        b, t, j, d = h.shape
        q, k, v = self.qkv(h).view(b, t, j, 3, self.heads, self.dh).permute(3, 0, 2, 4, 1, 5)
        mask = shared(cond, "temporal_mask", h, lambda: additive_mask(cond.temporal_mask, h.dtype))
        attn = attend(q, k, v, mask, self.p, self.training)
        attn = attn.permute(0, 3, 1, 2, 4).reshape(b, t, j, d)  # (B, J, H, T, dh) -> (B, T, J, d)
        return self.drop(self.out(attn))
