"""Evaluation metrics of the paper (spec F): FID, Proximity, Jerk ratio, IntraDivDiff; and a
realism score beside them (``realism``: how real motion moves, window by window)."""

from .classes import FID, IntraDivDiff, JerkRatio, Proximity
from .functional import fid, gt_intra_div, intra_div, jerk, patched_nn, proximity, realism
from .inputs import feature_positions, flatten_positions, metric_positions

__all__ = [
    "FID",
    "IntraDivDiff",
    "JerkRatio",
    "Proximity",
    "feature_positions",
    "fid",
    "flatten_positions",
    "gt_intra_div",
    "intra_div",
    "jerk",
    "metric_positions",
    "patched_nn",
    "proximity",
    "realism",
]
