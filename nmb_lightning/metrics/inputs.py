"""Metric inputs (spec F.2): root-relative world-axis joint positions, joints matched by name."""

from __future__ import annotations

import numpy as np

from ..motion import Motion, positions_from_features
from ..motion.reconstruct import positions_of


def flatten_positions(positions: np.ndarray, names: list[str]) -> np.ndarray:
    """(T, J, 3) global positions → (T, 3(J−1)): joints sorted by name (so two files of one
    character line up whatever their order), the root subtracted and dropped, world axes kept
    (no facing rotation)."""
    pos = np.asarray(positions, dtype=np.float64)
    rel = pos - pos[:, :1]
    order = [j for j in np.argsort(np.asarray(names, dtype=object), kind="stable") if j != 0]
    return rel[:, order].reshape(len(pos), -1)


def metric_positions(motion: Motion) -> np.ndarray:
    """:func:`flatten_positions` of a motion as a viewer draws it (FK on its offsets)."""
    return flatten_positions(positions_of(motion), motion.names)


def feature_positions(features: np.ndarray, names: list[str]) -> np.ndarray:
    """:func:`flatten_positions` of positions decoded from (T, J, 13) features (no export)."""
    return flatten_positions(positions_from_features(np.asarray(features, np.float64)), names)
