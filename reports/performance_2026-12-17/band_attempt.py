"""Windowed temporal attention computed on its band only.

The temporal mask lets frame i see frames [i-m, i+m+1] and the T-pose token 0, so on a long
clip most of the T×T score matrix is masked: a 241-frame blend with the 31-frame window uses
14 % of it. The full kernel still multiplies, exponentiates and sums every masked entry. Here
the frames are cut into blocks of ``BLOCK`` queries; each block attends to the T-pose token
and the ``BLOCK + lo + hi`` frames its rows can reach, in one fused call for all blocks.

The result is the full kernel's up to float summation order: a masked entry (additive -1e9)
has weight exp(-1e9 - max) = 0 exactly in float32, so leaving it out changes nothing. The band
is read off the mask itself (:func:`band_of`), once per batch, so any mask that is not a band
plus column 0 simply takes the full path.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

BLOCK = 16  # queries per block (bench network: 16 beat 8, 32 and 64 at 112-241 frames)
MIN_GAIN = 1.5  # use the band when it skips at least this factor of the score matrix


@dataclass(frozen=True)
class Band:
    """Frames 1..n see frames [i - lo, i + hi] and the T-pose column 0; blocks of ``block``."""

    lo: int
    hi: int
    n: int  # frames (tokens 1..n)
    block: int
    head: int = 1  # the T-pose query sees tokens [0, head)

    @property
    def groups(self) -> int:  # blocks of queries per batch item
        return -(-self.n // self.block)

    @property
    def window(self) -> int:  # frame keys one block's rows can reach
        return self.block + self.lo + self.hi


def band_of(allowed: torch.Tensor, block: int | None = None) -> Band | None:
    """The band of a (B, T+1, T+1) bool mask, or None when the full kernel is as cheap or the
    mask allows a frame-to-frame pair outside one band (then only the full path is exact)."""
    n, block = allowed.shape[-1] - 1, block or BLOCK
    if n < 2 or allowed.device.type != "cpu":  # the log-sum-exp kernel used is the CPU one
        return None
    frames = allowed[:, 1:, 1:]
    rows, cols = torch.nonzero(frames.any(0), as_tuple=True)
    if rows.numel() == 0:
        return None
    off = cols - rows
    lo, hi = max(0, int(-off.min())), max(0, int(off.max()))
    head = int(torch.nonzero(allowed[:, 0].any(0)).max()) + 1
    band = Band(lo, hi, n, block, head)
    full = (n + 1) ** 2
    if band.groups * block * (band.window + 1) + n + 1 > full / MIN_GAIN:
        return None
    return band


def block_mask(mask: torch.Tensor, band: Band) -> torch.Tensor:
    """(B, T+1, T+1) additive mask → (B·groups, 1, block, window): each block's frame rows
    against its window of frame keys (frames i0 - lo ...), NEG where a key is outside the clip
    (or belongs to the next batch item's rows of the shared buffer, see :func:`banded_sdpa`)."""
    from .attention import NEG

    b, n, g, q, w = mask.shape[0], band.n, band.groups, band.block, band.window
    rows = 1 + torch.arange(g * q, device=mask.device).view(g, q)  # frame token per row
    keys = (1 + torch.arange(g, device=mask.device) * q - band.lo)[:, None] + torch.arange(
        w, device=mask.device
    )
    ok = (keys >= 1) & (keys <= n)
    r = rows.clamp(max=n)[:, :, None].expand(g, q, w)
    c = keys.clamp(1, n)[:, None, :].expand(g, q, w)
    out = mask[:, r, c].masked_fill(~ok[None, :, None, :], NEG)  # (B, g, q, w)
    return out.reshape(b * g, 1, q, w)


def banded_sdpa(
    qkv: torch.Tensor, mask: torch.Tensor, blocks: torch.Tensor, band: Band
) -> torch.Tensor:
    """softmax(q kᵀ/√d + mask) v on the band. ``qkv``: the projection's (B, T+1, J, 3, H, d)
    output; ``mask``: the full (B, T+1, T+1) additive mask; ``blocks``: :func:`block_mask` of
    it. Returns (B, T+1, J, H·d), token-major as the output projection reads it.

    Per batch item, q, k and v of the frames are copied once, head-major, into a zero-padded
    buffer (the copy the full kernel's layout change makes anyway) where frame f sits at row
    lo + f - 1; every block's queries and its key window are then strided views of it
    (windows overlap, nothing is copied per block) and one fused call serves all blocks. The
    T-pose key, in every row's view, is merged afterwards from the kernel's log-sum-exp:
    out = lerp(v₀, o, σ(lse - s₀)).
    """
    b, t, j, _, h, d = qkv.shape
    n, g, nq, lo, width = band.n, band.groups, band.block, band.lo, band.window
    jh, rows = j * h, band.groups * band.block + band.lo + band.hi
    out = qkv.new_empty(b, t, j, h * d)
    kernel = torch.ops.aten._scaled_dot_product_flash_attention_for_cpu
    for i in range(b):
        buf = qkv.new_zeros(3, jh, rows, d)
        buf[:, :, lo : lo + n] = qkv[i, 1:].permute(2, 1, 3, 0, 4).reshape(3, jh, n, d)
        stride, base = (nq * d, rows * d, d, 1), jh * rows * d  # buf[c] starts at c · base
        q = buf.as_strided((g, jh, nq, d), stride, lo * d)
        k = buf.as_strided((g, jh, width, d), stride, base)
        v = buf.as_strided((g, jh, width, d), stride, 2 * base)
        o, lse = kernel(q, k, v, 0.0, False, attn_mask=blocks[i * g : (i + 1) * g])
        o = o.transpose(1, 2).reshape(g * nq, jh, d)[:n]  # token-major already: a view
        lse = lse.transpose(1, 2).reshape(g * nq, jh)[:n]
        k0, v0 = qkv[i, 0, :, 1].reshape(jh, d), qkv[i, 0, :, 2].reshape(jh, d)
        s0 = torch.einsum("hnd,hd->nh", buf[0, :, lo : lo + n], k0).mul_(d**-0.5)
        s0 += mask[i, 1:, :1]
        torch.lerp(v0, o, torch.sigmoid(lse - s0)[..., None], out=out[i, 1:].view(n, jh, d))
    e = band.head  # the T-pose query, against the keys it can see
    head = F.scaled_dot_product_attention(
        qkv[:, :1, :, 0].permute(0, 2, 3, 1, 4).reshape(b, jh, 1, d),
        qkv[:, :e, :, 1].permute(0, 2, 3, 1, 4).reshape(b, jh, e, d),
        qkv[:, :e, :, 2].permute(0, 2, 3, 1, 4).reshape(b, jh, e, d),
        attn_mask=mask[:, None, :1, :e],
    )
    out[:, :1] = head.view(b, j, h, 1, d).permute(0, 3, 1, 2, 4).reshape(b, 1, j, h * d)
    return out
