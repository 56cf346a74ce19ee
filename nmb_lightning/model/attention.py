"""Topology-aware spatial attention (spec C.2) and windowed temporal attention (C.3).

Both call PyTorch's fused ``scaled_dot_product_attention`` with an additive float mask that
carries the padding mask and, for the spatial case, the learned distance/relation biases.
Padded query rows attend to themselves so no row is fully masked (which would give NaN).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

NEG = -1e9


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


def _gather_bias(vec: torch.Tensor, table: torch.Tensor, codes: torch.Tensor) -> torch.Tensor:
    """vec (N, H, J, dh) · table[codes[b, i, j]] → (N, H, J, J), via one small matmul per type:
    (vec @ tableᵀ) then a gather by the code of each pair."""
    scores = torch.einsum("nhid,khd->nhik", vec, table)  # (N, H, J, types)
    return torch.gather(scores, -1, codes)


class SpatialAttention(nn.Module):
    """Attention over the joints of each frame with distance and relation biases.

    ``bias_form``: ``"key_i"`` reproduces the reference, where the key-side bias uses the query
    joint's own key k_i; ``"standard"`` uses k_j.
    """

    def __init__(self, d: int, heads: int, dropout: float = 0.1, bias_form: str = "key_i",
                 tables: RelationTables | None = None):
        super().__init__()
        if bias_form not in ("key_i", "standard"):
            raise ValueError(f"bias_form must be 'key_i' or 'standard', got {bias_form!r}")
        self.heads, self.dh, self.bias_form = heads, d // heads, bias_form
        self.qkv = nn.Linear(d, 3 * d)
        self.out = nn.Linear(d, d)
        self.drop = nn.Dropout(dropout)
        self.p = dropout
        self.tables = tables if tables is not None else RelationTables(d, heads)

    def forward(self, h: torch.Tensor, distances: torch.Tensor, relations: torch.Tensor,
                joint_mask: torch.Tensor) -> torch.Tensor:
        """h (B, T, J, d); distances, relations (B, J, J) long; joint_mask (B, J) bool."""
        b, t, j, d = h.shape
        q, k, v = self.qkv(h).view(b * t, j, 3, self.heads, self.dh).permute(2, 0, 3, 1, 4)
        tab = self.tables
        expand = (b, t, self.heads, j, j)

        def codes(c: torch.Tensor) -> torch.Tensor:
            return c[:, None, None].expand(*expand).reshape(b * t, self.heads, j, j)

        dist, rel = codes(distances), codes(relations)
        bias = _gather_bias(q, tab.per_head(tab.dist_q), dist) + _gather_bias(
            q, tab.per_head(tab.rel_q), rel)
        if self.bias_form == "key_i":
            bias = bias + _gather_bias(k, tab.per_head(tab.dist_k), dist) + _gather_bias(
                k, tab.per_head(tab.rel_k), rel)
        else:  # k_j · E[code_ij]: scores of key j against the codes of column j's pairs
            bias = bias + _gather_bias(k, tab.per_head(tab.dist_k), dist.transpose(-1, -2)
                                       ).transpose(-1, -2) + _gather_bias(
                k, tab.per_head(tab.rel_k), rel.transpose(-1, -2)).transpose(-1, -2)
        allowed = joint_mask[:, :, None] & joint_mask[:, None, :]
        allowed = allowed | torch.eye(j, dtype=torch.bool, device=h.device)
        mask = torch.zeros(b, j, j, device=h.device, dtype=h.dtype).masked_fill(~allowed, NEG)
        mask = mask[:, None, None].expand(*expand).reshape(b * t, self.heads, j, j)
        attn = F.scaled_dot_product_attention(q, k, v, attn_mask=bias / math.sqrt(self.dh) + mask,
                                              dropout_p=self.p if self.training else 0.0)
        attn = attn.transpose(1, 2).reshape(b, t, j, d)
        return self.drop(self.out(attn))


class TemporalAttention(nn.Module):
    """Attention over the frames of each joint under the windowed mask (T-pose token at 0)."""

    def __init__(self, d: int, heads: int, dropout: float = 0.1):
        super().__init__()
        self.heads, self.dh = heads, d // heads
        self.qkv = nn.Linear(d, 3 * d)
        self.out = nn.Linear(d, d)
        self.drop = nn.Dropout(dropout)
        self.p = dropout

    def forward(self, h: torch.Tensor, temporal_mask: torch.Tensor) -> torch.Tensor:
        """h (B, T, J, d); temporal_mask (B, T, T) bool (True = may attend)."""
        b, t, j, d = h.shape
        x = h.permute(0, 2, 1, 3)  # (B, J, T, d)
        q, k, v = self.qkv(x).view(b, j, t, 3, self.heads, self.dh).permute(3, 0, 1, 4, 2, 5)
        allowed = temporal_mask | torch.eye(t, dtype=torch.bool, device=h.device)
        mask = torch.zeros(b, t, t, device=h.device, dtype=h.dtype).masked_fill(~allowed, NEG)
        q, k, v = (z.reshape(b * j, self.heads, t, self.dh) for z in (q, k, v))
        mask = mask[:, None, None].expand(b, j, self.heads, t, t).reshape(b * j, self.heads, t, t)
        attn = F.scaled_dot_product_attention(q, k, v, attn_mask=mask,
                                              dropout_p=self.p if self.training else 0.0)
        attn = attn.view(b, j, self.heads, t, self.dh).permute(0, 3, 1, 2, 4).reshape(b, t, j, d)
        return self.drop(self.out(attn))
