"""Per-character z-score statistics, pooled as the reference does (spec A.7).

Pooling keeps the normalisation comparable across joints of one character (one scalar per
feature group for all non-root joints) so a rarely moving joint is not blown up by a tiny std.
"""

from __future__ import annotations

import numpy as np

GROUPS = (slice(0, 3), slice(3, 9), slice(9, 12))
STD_EPS = 1e-6


def pooled_stats(clips: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Mean and pooled std (J, 13) over every frame of ``clips`` (each (T, J, 13))."""
    frames = np.concatenate([np.asarray(c, dtype=np.float64) for c in clips], axis=0)
    mean = frames.mean(axis=0)
    raw = frames.std(axis=0)
    std = raw.copy()
    for g in GROUPS:
        std[0, g] = raw[0, g].mean()
        if std.shape[0] > 1:
            std[1:, g] = raw[1:, g].mean()
    contact = raw[:, 12]
    nonzero = contact > 0
    std[:, 12] = np.where(nonzero, contact[nonzero].mean() if nonzero.any() else 1.0, 1.0)
    return mean, std


def normalize(x: np.ndarray, mean: np.ndarray, std: np.ndarray) -> np.ndarray:
    """(x - mean) / (std + 1e-6), NaN-free (spec A.7)."""
    return np.nan_to_num((x - mean) / (std + STD_EPS))


def denormalize(x: np.ndarray, mean: np.ndarray, std: np.ndarray) -> np.ndarray:
    """Exact inverse of :func:`normalize` (the reference drops the epsilon here; we keep it so
    ``denormalize(normalize(x)) == x``)."""
    return x * (std + STD_EPS) + mean
