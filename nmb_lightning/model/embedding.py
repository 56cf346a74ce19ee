"""Token embeddings: the enrichment block (spec C.1) and sinusoidal encodings (C.6)."""

from __future__ import annotations

import torch
from torch import nn

from .dropout import FastDropout


def sinusoidal(positions: torch.Tensor, dim: int) -> torch.Tensor:
    """(..., dim) embedding, cosines first: φ_i = p / 10000^(i/(half-1)) (spec C.6)."""
    half = dim // 2
    i = torch.arange(half, device=positions.device, dtype=torch.float32)
    freqs = torch.exp(-torch.log(torch.tensor(10000.0)) * i / max(half - 1, 1))
    phi = positions.to(torch.float32)[..., None] * freqs
    return torch.cat([torch.cos(phi), torch.sin(phi)], dim=-1)


class EnrichmentBlock(nn.Module):
    """Motion and rest-pose tokens with root/joint-specific linears, joint-name embeddings and
    temporal positions. Output (B, T+1, J, d); frame 0 is the rest-pose ("T-pose") token.

    ``slots``: which of the 13 feature slots the block reads (the feature ablations feed the
    encoder fewer slots; ``None`` = all).
    """

    def __init__(
        self,
        d: int,
        name_dim: int,
        n_features: int = 13,
        slots: list[int] | None = None,
        name_dropout: float = 0.1,
    ):
        super().__init__()
        self.register_buffer(
            "slots",
            torch.tensor(slots if slots is not None else list(range(n_features))),
            persistent=False,
        )
        f = len(self.slots)
        self.root = nn.Linear(f, d)
        self.joint = nn.Linear(f, d)
        self.rest_root = nn.Linear(f, d)
        self.rest_joint = nn.Linear(f, d)
        self.names = nn.Sequential(FastDropout(name_dropout), nn.Linear(name_dim, d))
        self.d = d

    @staticmethod
    def _split(x: torch.Tensor, root: nn.Linear, joint: nn.Linear) -> torch.Tensor:
        return torch.cat([root(x[..., :1, :]), joint(x[..., 1:, :])], dim=-2)

    def forward(
        self,
        motion: torch.Tensor,
        rest: torch.Tensor,
        names: torch.Tensor,
        crop_start: torch.Tensor,
    ) -> torch.Tensor:
        """motion (B, T, J, F), rest (B, J, F), names (B, J, D), crop_start (B,)."""
        motion, rest = motion[..., self.slots], rest[..., self.slots]
        tokens = torch.cat(
            [
                self._split(rest, self.rest_root, self.rest_joint)[:, None],
                self._split(motion, self.root, self.joint),
            ],
            dim=1,
        )
        tokens = tokens + self.names(names)[:, None]
        n_t = motion.shape[1]
        pos = torch.arange(n_t + 1, device=motion.device)[None].expand(motion.shape[0], -1)
        pos = torch.where(pos > 0, pos + crop_start[:, None], pos)  # each sample its own offset
        return tokens + sinusoidal(pos, self.d)[:, :, None, :]
