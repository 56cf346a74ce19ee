"""From (generated) features back to a skeleton animation: rotations, positions, a Motion.

Three modes (the features carry both positions and rotations, and a network's outputs never
agree exactly):

* ``positions_ik``: ric positions (spec A.2 decoding), then IK from local identity (the
  reference's reconstruction, spec E.9, with our one-pass solver instead of 150 iterations);
* ``rotations``: FK of the predicted 6D rotations on the rest bones (root from the velocity
  integration);
* ``hybrid``: the predicted rotations, each corrected by the smallest rotation that points its
  bones at the predicted positions (keeps the predicted bone twist, lands on the positions).

Canonical space is the cache's (rest-relative rotations, rest offsets, metres-like scale);
:func:`to_original_space` undoes the rest-pose re-basing, scale, grounding and facing so the
BVH matches the character's source files.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from .canonical import CANONICAL_JOINT_CHANNELS, CANONICAL_ROOT_CHANNELS
from .features import local_rotations_from_features, positions_from_features, root_trajectory
from .ik import local_from_global, solve_ik
from .kinematics import (
    forward_kinematics,
    global_rotations,
    positions_from_global_rotations,
)
from .motion import Motion

MODES = ("positions_ik", "rotations", "hybrid")


@dataclass
class Reconstruction:
    """Local rotations (T, J, 3, 3), global positions (T, J, 3) and root positions (T, 3) in
    canonical space, plus the ric positions the features asked for."""

    local_rotations: np.ndarray
    positions: np.ndarray
    root: np.ndarray
    target_positions: np.ndarray

    @property
    def position_error(self) -> float:
        """Mean distance between the animation's joints and the features' ric positions."""
        return float(np.linalg.norm(self.positions - self.target_positions, axis=-1).mean())


def check_mode(mode: str) -> str:
    if mode not in MODES:
        raise ValueError(f"unknown reconstruction mode {mode!r} (choose {', '.join(MODES)})")
    return mode


def reconstruct(
    features: np.ndarray,
    parents: np.ndarray,
    offsets: np.ndarray,
    mode: str = "hybrid",
    refine_steps: int = 0,
) -> Reconstruction:
    """Rotations and positions of un-normalised features (T, J, 13) on a skeleton whose
    canonical rest offsets are ``offsets`` (J, 3)."""
    check_mode(mode)
    feats = np.asarray(features, dtype=np.float64)
    target = positions_from_features(feats)
    root = root_trajectory(feats)[0]
    if mode == "rotations":
        local = local_rotations_from_features(feats, parents)
        trans = np.repeat(np.asarray(offsets, dtype=np.float64)[None], len(feats), axis=0)
        trans[:, 0] = root
        pos = forward_kinematics(local, trans, parents)[1]
        return Reconstruction(local, pos, root, target)
    init = None
    if mode == "hybrid":
        init = torch.from_numpy(
            global_rotations(local_rotations_from_features(feats, parents), parents)
        )
    t = torch.from_numpy(target)
    g, pos = solve_ik(t, parents, offsets, init, refine_steps=refine_steps)
    local = local_from_global(g, parents).numpy()
    return Reconstruction(local, pos.numpy(), target[:, 0].copy(), target)


def canonical_motion(
    rec: Reconstruction,
    names: list[str],
    parents: np.ndarray,
    offsets: np.ndarray,
    frame_time: float,
    source: str | None = None,
) -> Motion:
    """The reconstruction as a Motion in canonical space (root 6 channels, joints 3, childless
    joints as named End Sites)."""
    n_j = len(names)
    has_child = np.zeros(n_j, dtype=bool)
    has_child[np.asarray(parents)[1:]] = True
    channels = [CANONICAL_ROOT_CHANNELS] + [
        CANONICAL_JOINT_CHANNELS if has_child[j] else () for j in range(1, n_j)
    ]
    local = rec.local_rotations.copy()
    local[:, ~has_child] = np.eye(3)
    local[:, 0] = rec.local_rotations[:, 0]
    trans = np.repeat(np.asarray(offsets, dtype=np.float64)[None], len(local), axis=0)
    trans[:, 0] = rec.root
    return Motion(
        list(names),
        np.asarray(parents),
        np.asarray(offsets, dtype=np.float64),
        channels,
        local,
        trans,
        float(frame_time),
        source,
    )


def to_original_space(
    motion: Motion,
    raw_offsets: np.ndarray,
    rest_rotations: np.ndarray,
    facing: np.ndarray,
    scale: float,
    ground: float,
) -> Motion:
    """Undo canonicalisation (spec A.4): raw offsets and scale, rotations no longer relative to
    the rest pose, and the rest file's own orientation (``facing`` is the yaw that turned it
    onto +Z). The root keeps the canonical trajectory, at the origin in x/z."""
    g = global_rotations(motion.rotations, motion.parents)
    g_raw = facing.T @ g @ rest_rotations  # canonical G = r G_raw Q0ᵀ
    par = motion.parents
    local = g_raw.copy()
    local[:, 1:] = np.swapaxes(g_raw[:, par[1:]], -1, -2) @ g_raw[:, 1:]
    root = motion.translations[:, 0].copy()
    root[:, 1] += ground
    root = (facing.T @ (root / scale)[..., None])[..., 0]
    trans = np.repeat(np.asarray(raw_offsets, dtype=np.float64)[None], motion.n_frames, axis=0)
    trans[:, 0] = root
    return motion.replace(
        offsets=np.asarray(raw_offsets, dtype=np.float64), rotations=local, translations=trans
    )


def positions_of(motion: Motion) -> np.ndarray:
    """Global joint positions (F, J, 3) of a motion drawn with its rest offsets (the BVH as a
    viewer shows it; non-root position channels ignored)."""
    return positions_from_global_rotations(
        global_rotations(motion.rotations, motion.parents),
        motion.offsets,
        motion.translations[:, 0],
        motion.parents,
    )


__all__ = [
    "MODES",
    "Reconstruction",
    "canonical_motion",
    "check_mode",
    "positions_of",
    "reconstruct",
    "to_original_space",
]
