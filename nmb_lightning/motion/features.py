"""The AnyTop-style 13-feature joint representation (spec A.2) and its inverse.

Layout per joint: ``[0:3]`` root-relative position in the per-frame facing frame (height kept
absolute), ``[3:9]`` 6D of the parent's local rotation (root row: the facing rotation),
``[9:12]`` velocity expressed in the next frame's facing frame, ``[12]`` foot contact.
A clip of F frames gives T = F - 1 feature frames.
"""

from __future__ import annotations

import numpy as np

from .kinematics import forward_kinematics
from .rotations import facing_rotation, matrix_to_6d, sixd_to_matrix, yaw_matrix

N_FEATURES = 13
POS, ROT, VEL, CONTACT = slice(0, 3), slice(3, 9), slice(9, 12), 12
FOOT_CONTACT_VEL_THRESH = 0.002
FOOT_CONTACT_HEIGHT_THRESH = 0.3


def facing_rotations(
    positions: np.ndarray, face_joints: list[int], yaw_deg: float = 0.0
) -> np.ndarray:
    """Per-frame yaw (F, 3, 3) turning the character's forward onto +Z (spec A.3)."""
    r_hip, l_hip, r_sh, l_sh = face_joints
    across = (positions[..., r_hip, :] - positions[..., l_hip, :]) + (
        positions[..., r_sh, :] - positions[..., l_sh, :]
    )
    rot = facing_rotation(across)
    if yaw_deg:
        rot = yaw_matrix(np.deg2rad(yaw_deg)) @ rot
    return rot


def extract_features(
    positions: np.ndarray,
    local_rotations: np.ndarray,
    parents: np.ndarray,
    face_joints: list[int],
    foot_joints: list[int],
    *,
    yaw_deg: float = 0.0,
    vel_thresh: float = FOOT_CONTACT_VEL_THRESH,
    height_thresh: float = FOOT_CONTACT_HEIGHT_THRESH,
) -> np.ndarray:
    """Features (F-1, J, 13) from global positions (F, J, 3) and local rotations (F, J, 3, 3)."""
    n_frames, n_joints = positions.shape[:2]
    if n_frames < 2:
        raise ValueError(f"features need at least 2 frames, got {n_frames}")
    face = facing_rotations(positions, face_joints, yaw_deg)  # (F, 3, 3)
    out = np.empty((n_frames - 1, n_joints, N_FEATURES))

    rel = positions[:-1].copy()
    rel[..., 0] -= rel[:, :1, 0]
    rel[..., 2] -= rel[:, :1, 2]
    out[..., POS] = np.einsum("fab,fjb->fja", face[:-1], rel)

    out[:, 0, ROT] = matrix_to_6d(face[:-1])
    out[:, 1:, ROT] = matrix_to_6d(local_rotations[:-1, parents[1:]])

    step = positions[1:] - positions[:-1]
    out[..., VEL] = np.einsum("fab,fjb->fja", face[1:], step)

    contact = np.zeros((n_frames - 1, n_joints))
    if len(foot_joints):
        feet = np.asarray(foot_joints)
        moved = np.sum(step[:, feet] ** 2, axis=-1)
        low = np.abs(positions[1:, feet, 1])
        contact[:, feet] = (moved <= vel_thresh) & (low <= height_thresh)
    out[..., CONTACT] = contact
    return out


def root_trajectory(
    features: np.ndarray, root_xz0: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Root positions (T, 3) and facing rotations (T, 3, 3) recovered from features.

    x/z integrate the root velocity (frame t-1's velocity is in frame t's facing frame), y is
    slot 1. The trajectory starts at ``root_xz0`` (default the origin).
    """
    face = sixd_to_matrix(features[:, 0, ROT])
    world_step = np.einsum("fba,fb->fa", face[1:], features[:-1, 0, VEL])  # face^T @ v
    root = np.zeros((features.shape[0], 3))
    root[1:, 0] = np.cumsum(world_step[:, 0])
    root[1:, 2] = np.cumsum(world_step[:, 2])
    if root_xz0 is not None:
        root[:, 0] += root_xz0[0]
        root[:, 2] += root_xz0[1]
    root[:, 1] = features[:, 0, 1]
    return root, face


def positions_from_features(features: np.ndarray, root_xz0: np.ndarray | None = None) -> np.ndarray:
    """Global joint positions (T, J, 3) from the ric slots (spec A.2 decoding)."""
    root, face = root_trajectory(features, root_xz0)
    world = np.einsum("fba,fjb->fja", face, features[..., POS])  # face^T @ ric
    world[..., 0] += root[:, None, 0]
    world[..., 2] += root[:, None, 2]
    return world


def local_rotations_from_features(features: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """Local rotations (T, J, 3, 3) from the 6D slots; leaves (no child carries them) get I."""
    n_frames, n_joints = features.shape[:2]
    rots = np.empty((n_frames, n_joints, 3, 3))
    rots[:] = np.eye(3)
    first_child = {}
    for j in range(n_joints - 1, 0, -1):
        first_child[int(parents[j])] = j
    for p, c in first_child.items():
        rots[:, p] = sixd_to_matrix(features[:, c, ROT])
    return rots


def positions_from_rotations(
    features: np.ndarray,
    parents: np.ndarray,
    offsets: np.ndarray,
    root_xz0: np.ndarray | None = None,
) -> np.ndarray:
    """Global positions (T, J, 3) by FK of the 6D rotations on the rest ``offsets`` (J, 3)."""
    rots = local_rotations_from_features(features, parents)
    trans = np.repeat(np.asarray(offsets, dtype=np.float64)[None], features.shape[0], axis=0)
    trans[:, 0] = root_trajectory(features, root_xz0)[0]
    return forward_kinematics(rots, trans, parents)[1]
