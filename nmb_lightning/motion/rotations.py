"""Rotation conversions used by the motion layer.

Euler angles go through :class:`scipy.spatial.transform.Rotation` (vectorised C code, every axis
order); the torch side uses ``roma``. What lives here is only the project's conventions:
BVH Euler orders, the 6D layout of the representation and the facing (yaw) rotation.

Conventions
-----------
* Matrices act on column vectors: ``v_parent = R @ v_child``.
* A BVH channel order such as ``Zrotation Xrotation Yrotation`` means ``R = Rz @ Rx @ Ry``:
  scipy's *intrinsic* (upper-case) sequence ``"ZXY"``.
* 6D = the first two **columns** of R, concatenated: ``[R[:, 0], R[:, 1]]`` (spec A.2).
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.spatial.transform import Rotation

IDENTITY_6D = np.array([1.0, 0.0, 0.0, 0.0, 1.0, 0.0])


def axis_rotation(axis: str, angle_rad: np.ndarray) -> np.ndarray:
    """Elementary rotations (..., 3, 3) about ``axis`` ('X', 'Y' or 'Z')."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    out = np.zeros((*np.shape(angle_rad), 3, 3))
    i = "XYZ".index(axis.upper())
    j, k = (i + 1) % 3, (i + 2) % 3
    out[..., i, i] = 1.0
    out[..., j, j] = c
    out[..., k, k] = c
    out[..., j, k] = -s
    out[..., k, j] = s
    return out


def euler_to_matrix(angles_deg: np.ndarray, order: str) -> np.ndarray:
    """Intrinsic Euler angles in degrees, shape (..., len(order)), to matrices (..., 3, 3).

    ``R = R_order[0] @ R_order[1] @ ...``. Composed with numpy here rather than scipy because
    this is the hot path of BVH parsing and the direct product is several times faster; the
    tests check it against :class:`scipy.spatial.transform.Rotation`.
    """
    rad = np.deg2rad(np.asarray(angles_deg, dtype=np.float64))
    if not order:
        return np.broadcast_to(np.eye(3), (*rad.shape[:-1], 3, 3)).copy()
    out = axis_rotation(order[0], rad[..., 0])
    for k in range(1, len(order)):
        out = out @ axis_rotation(order[k], rad[..., k])
    return out


def matrix_to_euler(mats: np.ndarray, order: str) -> np.ndarray:
    """Matrices (..., 3, 3) to intrinsic Euler angles in degrees (..., 3) for a 3-axis ``order``."""
    mats = np.asarray(mats, dtype=np.float64)
    lead = mats.shape[:-2]
    with warnings.catch_warnings():
        # Gimbal lock only means one angle is arbitrary; the matrix still round-trips exactly.
        warnings.simplefilter("ignore", UserWarning)
        ang = Rotation.from_matrix(mats.reshape(-1, 3, 3)).as_euler(order.upper(), degrees=True)
    return ang.reshape(*lead, 3)


def matrix_to_6d(mats: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (..., 6): first column then second column."""
    return np.concatenate([mats[..., :, 0], mats[..., :, 1]], axis=-1)


def sixd_to_matrix(d6: np.ndarray) -> np.ndarray:
    """(..., 6) -> (..., 3, 3) by Gram-Schmidt (x = a/|a|, z = x×b/|x×b|, y = z×x).

    Degenerate inputs (NaN, a zero first vector, b parallel to a), which a network can emit,
    give a valid rotation instead of NaN: the x axis falls back to +X, z to a perpendicular of
    x. Regular inputs are unaffected.
    """
    d6 = np.nan_to_num(np.asarray(d6, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    a, b = d6[..., 0:3], d6[..., 3:6]
    na = np.linalg.norm(a, axis=-1, keepdims=True)
    a = np.where(na < 1e-12, np.array([1.0, 0.0, 0.0]), a)
    x = a / np.linalg.norm(a, axis=-1, keepdims=True)
    z = np.cross(x, b)
    nz = np.linalg.norm(z, axis=-1, keepdims=True)
    if np.any(nz < 1e-12):
        helper = np.where(
            np.abs(x[..., :1]) < 0.9, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
        )
        z = np.where(nz < 1e-12, np.cross(x, helper), z)
        nz = np.linalg.norm(z, axis=-1, keepdims=True)
    z = z / nz
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)


def yaw_matrix(angle_rad: np.ndarray | float) -> np.ndarray:
    """Rotation about +Y by ``angle_rad``: (..., 3, 3)."""
    angle = np.asarray(angle_rad, dtype=np.float64)
    c, s = np.cos(angle), np.sin(angle)
    z, o = np.zeros_like(c), np.ones_like(c)
    return np.stack(
        [np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2
    )


def facing_rotation(across: np.ndarray) -> np.ndarray:
    """Yaw rotations (..., 3, 3) that turn the forward direction ``Y × across`` onto +Z.

    ``across`` points from the character's left to its right side (spec A.3); the forward
    vector is horizontal by construction, so the shortest-arc rotation onto +Z is a pure yaw.
    """
    fwd_x = across[..., 2]  # (Y × a).x = a.z
    fwd_z = -across[..., 0]  # (Y × a).z = -a.x
    return yaw_matrix(-np.arctan2(fwd_x, fwd_z))
