"""The spatio-temporal transformer layer (spec C.4) and the semantic modulation (C.8)."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from ..data.collate import Conditions
from .attention import RelationTables, SpatialAttention, TemporalAttention
from .dropout import FastDropout, keep_mask, uses_torch_kernel
from .lean import feed_forward


class SemanticModulation(nn.Module):
    """Δ = Dropout(W_out(φ(z) ⊙ σ(MLP([h; z])))) with MLP = Linear(2d→d) → LN → GELU → Linear.

    z is one code per frame, the same for every joint, so its part of the first Linear and
    φ(z) are computed per frame and broadcast over joints (the concatenation [h; z] is never
    built): the same function with J times fewer products for the z half.
    """

    def __init__(self, d: int, dropout: float = 0.1):
        super().__init__()
        self.gate = nn.Sequential(nn.Linear(2 * d, d), nn.LayerNorm(d), nn.GELU(), nn.Linear(d, d))
        self.value = nn.Linear(d, d)
        self.out = nn.Linear(d, d)
        self.drop = FastDropout(dropout)

    def forward(self, h: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        """h (B, T, J, d); z (B, T, d), one code per frame, broadcast over joints."""
        first, rest = self.gate[0], self.gate[1:]
        d = h.shape[-1]
        w_h, w_z = first.weight[:, :d], first.weight[:, d:]
        pre = F.linear(h, w_h, first.bias) + F.linear(z, w_z)[:, :, None, :]
        g = torch.sigmoid(rest(pre))
        return self.drop(self.out(self.value(z)[:, :, None, :] * g))


class STTLayer(nn.Module):
    """Post-LN layer: [+ timestep] → spatial → temporal → [modulation] → FFN.

    ``timestep``: add a per-layer projection of the diffusion-step embedding first.
    ``modulation``: ``None`` (encoder, AnyTop), ``"inside"`` (reference code: after temporal
    attention) or ``"after"`` (paper: after the FFN).
    """

    def __init__(
        self,
        d: int = 128,
        heads: int = 4,
        ffn: int = 1024,
        dropout: float = 0.1,
        timestep: bool = False,
        modulation: str | None = None,
        bias_form: str = "key_i",
        tables: RelationTables | None = None,
        n_codes: int = 6,
        recompute_ffn: bool = False,
    ):
        super().__init__()
        if modulation not in (None, "inside", "after"):
            raise ValueError(f"modulation must be None, 'inside' or 'after', got {modulation!r}")
        self.time = nn.Linear(d, d) if timestep else None
        self.spatial = SpatialAttention(d, heads, dropout, bias_form, tables, n_codes)
        self.temporal = TemporalAttention(d, heads, dropout)
        self.norm_s, self.norm_t, self.norm_f = nn.LayerNorm(d), nn.LayerNorm(d), nn.LayerNorm(d)
        self.placement = modulation
        if modulation:
            self.modulation = SemanticModulation(d, dropout)
            self.norm_m = nn.LayerNorm(d)
        self.ffn = nn.Sequential(
            nn.Linear(d, ffn),
            nn.GELU(),
            FastDropout(dropout),
            nn.Linear(ffn, d),
            FastDropout(dropout),
        )
        # training on a CPU: recompute the FFN's wide hidden layer in the backward pass
        # instead of keeping it (one more d×ffn matmul per layer; ~1/4 fewer kept activations)
        self.recompute_ffn = recompute_ffn

    def _ffn(self, h: torch.Tensor) -> torch.Tensor:
        """The FFN; while training on a CPU through :func:`.lean.feed_forward`, which keeps
        the GELU input but not its dropped output (the same numbers, less memory)."""
        if not (self.training and torch.is_grad_enabled()) or uses_torch_kernel(h):
            return self.ffn(h)
        first, _, drop, second, drop_out = self.ffn
        shape = (*h.shape[:-1], first.out_features)
        keep, scale = keep_mask(shape, drop.p, h.device) if drop.p > 0 else (None, 1.0)
        return drop_out(feed_forward(h, first, second, keep, scale, self.recompute_ffn))

    def forward(
        self,
        h: torch.Tensor,
        cond: Conditions,
        temb: torch.Tensor | None = None,
        z: torch.Tensor | None = None,
    ) -> torch.Tensor:
        if self.time is not None:
            h = h + self.time(temb)[:, None, None, :]
        h = self.norm_s(h + self.spatial(h, cond))
        h = self.norm_t(h + self.temporal(h, cond))
        if self.placement == "inside":
            h = self.norm_m(h + self.modulation(h, z))
        h = self.norm_f(h + self._ffn(h))
        if self.placement == "after":
            h = self.norm_m(h + self.modulation(h, z))
        return h
