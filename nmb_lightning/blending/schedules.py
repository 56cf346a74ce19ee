"""Blending coefficients α(n) over the transition (spec E.3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

KINDS = ("linear", "ease", "constant")


@dataclass(frozen=True)
class Schedule:
    """``linear``: α = u; ``ease``: the cosine ease s(u) = ½(1 − cos πu) for ``strength`` 1,
    else the symmetric power curve of s; ``constant``: α = ``value`` throughout (the
    intersection benchmark). u runs over [0, 1] with both ends included."""

    kind: str = "ease"
    strength: float = 1.0
    value: float = 0.5

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown schedule {self.kind!r} (choose {', '.join(KINDS)})")
        if self.kind == "ease" and not self.strength > 0:
            raise ValueError(f"ease strength must be > 0, got {self.strength}")

    def ramp(self, n: int) -> np.ndarray:
        """α at the ``n`` transition frames."""
        u = np.linspace(0.0, 1.0, n) if n > 1 else np.full(n, 0.5)
        if self.kind == "linear":
            return u
        if self.kind == "constant":
            return np.full(n, float(self.value))
        s = 0.5 * (1.0 - np.cos(np.pi * u))
        if self.strength == 1.0:
            return s
        k = self.strength
        return np.where(s <= 0.5, 0.5 * (2 * s) ** k, 1 - 0.5 * (2 * (1 - s)) ** k)
