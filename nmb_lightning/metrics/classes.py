"""The paper's metrics as torchmetrics ``Metric`` classes.

Each ``update`` scores one generated sample (a pair's transition) and appends the value to a
list state reduced by concatenation, so a DDP evaluation gathers every rank's values and
``compute`` aggregates exactly as one process would: FID as mean ± standard error over pairs
(spec F.6), the others as mean ± population std over samples with NaNs skipped (F.7).
"""

from __future__ import annotations

import numpy as np
import torch
from torchmetrics import Metric
from torchmetrics.utilities import dim_zero_cat

from . import functional as F


class _PerSample(Metric):
    full_state_update = False
    higher_is_better = False
    standard_error = False  # FID: ± is a standard error; the others: population std

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_state("values", default=[], dist_reduce_fx="cat")

    def _add(self, value: float) -> None:
        self.values.append(torch.tensor([value], dtype=torch.float64, device=self.device))

    def last(self) -> float:
        """The value the latest ``update`` scored (in this process), e.g. for breakdowns."""
        return float(self.values[-1])

    def compute(self) -> dict[str, torch.Tensor]:
        vals = self.values  # a list, or one tensor once synced across processes
        empty = isinstance(vals, list) and not vals
        v = torch.zeros(0, dtype=torch.float64) if empty else dim_zero_cat(vals)
        v = v[torch.isfinite(v)]
        n = v.numel()
        if n == 0:
            nan = torch.tensor(float("nan"), dtype=torch.float64)
            return {
                "mean": nan,
                "std": nan,
                "se": nan,
                "median": nan,
                "q1": nan,
                "q3": nan,
                "n": torch.tensor(0),
            }
        std = v.std(unbiased=self.standard_error) if n > 1 else torch.tensor(0.0, dtype=v.dtype)
        se = (v.std(unbiased=True) / n**0.5) if n > 1 else torch.tensor(float("nan"))
        # quartiles and median interpolated as numpy does (not torch.median's lower middle)
        q1, med, q3 = torch.quantile(v, torch.tensor([0.25, 0.5, 0.75], dtype=v.dtype))
        return {
            "mean": v.mean(),
            "std": std,
            "se": se,
            "median": med,
            "q1": q1,
            "q3": q3,
            "n": torch.tensor(n),
        }


class FID(_PerSample):
    """FID in semantic-encoder space per pair (spec F.6): generated codes vs reference codes."""

    standard_error = True

    def update(
        self, generated: np.ndarray | torch.Tensor, reference: np.ndarray | torch.Tensor
    ) -> None:
        self._add(F.fid(_np(generated), _np(reference)))


class Proximity(_PerSample):
    """Patched nearest neighbour of the transition against the character's clip pool (F.3)."""

    def __init__(self, tmin: int = F.TMIN, **kwargs):
        super().__init__(**kwargs)
        self.tmin = tmin

    def update(self, transition: np.ndarray, pool: list[np.ndarray]) -> None:
        self._add(F.proximity(_np(transition), [_np(p) for p in pool], self.tmin))


class JerkRatio(_PerSample):
    """jerk(transition) / mean jerk of the character's ground-truth clips (F.4); ~1 is best."""

    higher_is_better = None

    def update(self, transition: np.ndarray, gt_pool_jerk: float) -> None:
        self._add(F.jerk(_np(transition)) / gt_pool_jerk if gt_pool_jerk > 0 else float("nan"))


class IntraDivDiff(_PerSample):
    """|intra-diversity of the transition − the character's ground-truth intra-diversity|
    (F.5), windows of 15 frames, 10 random pairs from a seeded generator."""

    def __init__(self, window: int = F.TMIN, samples: int = 10, **kwargs):
        super().__init__(**kwargs)
        self.window, self.samples = window, samples

    def update(self, transition: np.ndarray, gt_intra_div: float, seed: int = 0) -> None:
        rng = np.random.default_rng(seed)
        self._add(abs(F.intra_div(_np(transition), rng, self.window, self.samples) - gt_intra_div))


def _np(x) -> np.ndarray:
    return (
        x.detach().cpu().double().numpy()
        if isinstance(x, torch.Tensor)
        else np.asarray(x, dtype=np.float64)
    )
