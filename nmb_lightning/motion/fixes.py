"""Explicit structural clean-ups applied after reading (never hidden in the reader).

``fix_redundant_root`` is spec G.3: many Truebones exports put a zero-offset joint right below
the root (Chicken: ``Hips`` → ``Bip01_Pelvis``). Two coincident joints carry no extra geometry,
and AnyTop's joint order (which the published face-joint indices refer to) has one of them
removed, so the dataset pipeline applies this fix to every clip.
"""

from __future__ import annotations

import numpy as np

from .motion import POSITION_CHANNELS, Motion

REDUNDANT_OFFSET_TOL = 1e-6


def fix_redundant_root(motion: Motion, tol: float = REDUNDANT_OFFSET_TOL) -> Motion:
    """Remove a redundant joint at the top of the tree, keeping every other joint's motion.

    When joint 1 is a child of the root with an offset of (almost) zero:
    * if joint 1 is a leaf it is dropped;
    * else, if the root has no other child, the root is dropped and joint 1 becomes the root,
      carrying the composed transform (rotation ``R_root @ R_1``, position
      ``t_root + R_root @ t_1``), so all global positions stay exactly as they were.
    Otherwise the motion is returned unchanged.
    """
    if motion.n_joints < 2 or motion.parents[1] != 0:
        return motion
    if np.linalg.norm(motion.offsets[1]) > tol:
        return motion
    children = motion.skeleton.children
    if not children[1]:
        return _drop_joint(motion, 1)
    if len(children[0]) == 1:
        return _merge_root_into_child(motion)
    return motion


def _drop_joint(motion: Motion, j: int) -> Motion:
    keep = np.array([k for k in range(motion.n_joints) if k != j])
    parents = motion.parents[keep]
    parents = np.where(parents > j, parents - 1, parents)
    return motion.replace(
        names=[motion.names[k] for k in keep],
        parents=parents,
        offsets=motion.offsets[keep],
        channels=[motion.channels[k] for k in keep],
        rotations=motion.rotations[:, keep],
        translations=motion.translations[:, keep],
    )


def _merge_root_into_child(motion: Motion) -> Motion:
    r0, r1 = motion.rotations[:, 0], motion.rotations[:, 1]
    t0, t1 = motion.translations[:, 0], motion.translations[:, 1]
    rotations = motion.rotations[:, 1:].copy()
    translations = motion.translations[:, 1:].copy()
    rotations[:, 0] = r0 @ r1
    translations[:, 0] = t0 + (r0 @ t1[..., None])[..., 0]
    pos = tuple(c for c in motion.channels[0] if c in POSITION_CHANNELS)
    rot1 = tuple(c for c in motion.channels[1] if c not in POSITION_CHANNELS)
    rot0 = tuple(c for c in motion.channels[0] if c not in POSITION_CHANNELS)
    offsets = motion.offsets[1:].copy()
    offsets[0] = motion.offsets[0] + motion.offsets[1]
    parents = motion.parents[1:] - 1
    parents[0] = -1
    return motion.replace(
        names=motion.names[1:],
        parents=parents,
        offsets=offsets,
        channels=[pos + (rot1 or rot0)] + motion.channels[2:],
        rotations=rotations,
        translations=translations,
    )
