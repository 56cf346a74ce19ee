"""Numerical faults: degenerate 6D rotations, SLERP and FID inputs stay finite."""

from __future__ import annotations

import numpy as np
import torch

from nmb_lightning.blending import slerp
from nmb_lightning.diffusion.losses import sixd_to_rotmat
from nmb_lightning.metrics import fid
from nmb_lightning.motion.rotations import matrix_to_6d, sixd_to_matrix


def _is_rotation(m: np.ndarray) -> bool:
    eye = np.broadcast_to(np.eye(3), m.shape)
    return bool(
        np.allclose(np.swapaxes(m, -1, -2) @ m, eye, atol=1e-6)
        and np.allclose(np.linalg.det(m), 1.0, atol=1e-6)
    )


def test_gram_schmidt_at_degenerate_inputs():
    bad = np.array(
        [
            [0, 0, 0, 0, 0, 0],
            [1, 0, 0, 2, 0, 0],
            [np.nan, 1, 0, 0, 1, 0],
            [0, 0, 0, 0, 1, 0],
            [1, 2, 3, np.inf, 0, 0],
        ],
        dtype=float,
    )
    m = sixd_to_matrix(bad)
    assert np.isfinite(m).all() and _is_rotation(m)
    good = np.random.default_rng(0).normal(size=(20, 6))
    r = sixd_to_matrix(good)
    np.testing.assert_allclose(sixd_to_matrix(matrix_to_6d(r)), r, atol=1e-12)  # unchanged
    t = sixd_to_rotmat(torch.tensor(bad[:4], dtype=torch.float32, requires_grad=True))
    assert torch.isfinite(t).all()
    t.sum().backward()


def test_slerp_at_zero_and_opposite_vectors():
    z = torch.zeros(3, 8)
    v = torch.randn(3, 8)
    for a, b in ((z, z), (z, v), (v, -v)):
        assert torch.isfinite(slerp(a, b, torch.full((3,), 0.5))).all()


def test_fid_of_rank_deficient_sets_is_finite():
    rng = np.random.default_rng(1)
    basis = rng.normal(size=(2, 16))
    a = rng.normal(size=(40, 2)) @ basis  # rank 2 in 16 dimensions
    b = rng.normal(size=(30, 2)) @ basis + 0.5
    assert np.isfinite(fid(a, b)) and fid(a, b) > 0
    assert abs(fid(a, a)) < 1e-4
    assert np.isfinite(fid(np.ones((5, 4)), np.ones((5, 4))))  # zero covariance
