"""The output timeline of a blend (spec E.3) or a retargeting (E.7)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .schedules import Schedule

MODES = ("in_skel", "cross", "retarget")


@dataclass(frozen=True)
class Timeline:
    """Reference on [0, n_ref), target from ``tgt_s`` = n_ref − overlap, the transition is
    their overlap. Retargeting: the target alone, α ≡ 1, output length n_tgt."""

    n_ref: int
    n_tgt: int
    overlap: int
    mode: str

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"unknown blend mode {self.mode!r} (choose {', '.join(MODES)})")
        if self.mode != "retarget":
            short = min(self.n_ref, self.n_tgt)
            if not 1 <= self.overlap <= short:
                raise ValueError(
                    f"overlap {self.overlap} must be between 1 and the shorter "
                    f"clip's length ({short} frames)"
                )

    @property
    def tgt_s(self) -> int:
        return 0 if self.mode == "retarget" else self.n_ref - self.overlap

    @property
    def n_out(self) -> int:
        return self.n_tgt if self.mode == "retarget" else self.n_ref + self.n_tgt - self.overlap

    @property
    def transition(self) -> tuple[int, int]:
        return (0, 0) if self.mode == "retarget" else (self.tgt_s, self.n_ref)

    def alpha(self, schedule: Schedule) -> np.ndarray:
        """α (n_out,): 0 on pure-reference frames, 1 on pure-target frames."""
        if self.mode == "retarget":
            return np.ones(self.n_out)
        a = np.zeros(self.n_out)
        s, e = self.transition
        a[s:e] = schedule.ramp(e - s)
        a[e:] = 1.0
        return a

    def zones(self) -> dict:
        """The zones JSON written next to each output."""
        s, e = self.transition
        return {
            "mode": self.mode,
            "frames": self.n_out,
            "ref": [0, 0 if self.mode == "retarget" else self.n_ref],
            "tgt": [self.tgt_s, self.tgt_s + self.n_tgt],
            "overlap": [s, e],
            "pre": [0, s],
            "post": [e, self.n_out],
            "same_skeleton": self.mode == "in_skel",
        }
