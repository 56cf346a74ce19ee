"""The realism score: held-out real motion of the kind the reference holds scores best."""

from __future__ import annotations

import numpy as np
import pytest

from nmb_lightning.metrics import functional as F


def _gait(freq: np.ndarray, amp: float = 1.0, phase: float = 0.0) -> np.ndarray:
    """(T, 6): three 'joints' swinging in x and y at the per-frame frequency ``freq`` (so a
    changing frequency is a real change of gait, phase-continuous)."""
    theta = phase + 2 * np.pi * np.cumsum(freq) / 30.0
    cols = [amp * np.sin(theta + k) for k in range(3)] + [
        0.5 * amp * np.cos(2 * theta + k) for k in range(3)
    ]
    return np.stack(cols, axis=1)


RAMP = np.concatenate([np.full(40, 1.0), np.linspace(1.0, 2.0, 30), np.full(40, 2.0)])


def _takes(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Walks (1 Hz), runs (2 Hz) and walk-to-run transitions, each take its own cadence."""
    out = []
    for _ in range(n):
        c = rng.uniform(0.93, 1.07)
        out.append(_gait(np.full(120, 1.0 * c), phase=rng.uniform(0, 6)))
        out.append(_gait(np.full(120, 2.0 * c), phase=rng.uniform(0, 6)))
        out.append(_gait(RAMP * c, phase=rng.uniform(0, 6)))
    return out


def test_a_held_out_real_transition_scores_best():
    rng = np.random.default_rng(0)
    reference = _takes(rng, 3)
    c = 1.02  # a cadence none of the reference takes has
    real = _gait(RAMP * c, phase=0.4)
    walk, run = _gait(np.full(110, c), phase=0.4), _gait(np.full(110, 2 * c), phase=1.9)
    a = np.clip((np.arange(110) - 40) / 30, 0, 1)[:, None]
    candidates = {
        "real": real,
        "crossfade": (1 - a) * walk + a * run,
        "hard cut": np.concatenate([walk[:55], run[55:]]),
        "shaky": real + rng.normal(0, 0.05, real.shape),
    }
    scores = {k: F.realism(v[30:80], reference) for k, v in candidates.items()}
    assert min(scores, key=scores.get) == "real", scores
    assert scores["real"] < 0.5 * min(v for k, v in scores.items() if k != "real"), scores


def test_a_copy_of_reference_frames_scores_zero_and_short_input_is_refused():
    rng = np.random.default_rng(1)
    reference = _takes(rng, 1)
    assert F.realism(reference[0][10:40], reference) == pytest.approx(0.0, abs=1e-6)
    with pytest.raises(ValueError, match="no 8-frame window"):
        F.realism(reference[0][:5], reference)
    with pytest.raises(ValueError, match="no reference clip"):
        F.realism(reference[0], [reference[0][:4]])
