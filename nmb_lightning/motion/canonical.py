"""Canonicalisation of raw clips against their character's rest pose (spec A.3, A.4, A.6, G.2).

The canonical space: the character faces +Z at a clip's first frame, its root starts at the
origin in x/z, bones are scaled so their mean length is ``HML_AVG_BONELEN`` (about metres of an
average human), the rest pose's lowest point is at height 0, and local rotations are relative
to the rest pose (identity = as in the T-pose). The rest offsets become the T-pose's world-frame
bone vectors.

Deliberate differences from the reference pipeline (features are unchanged by them):
* no IK rebuild of the T-pose: rotations are re-based on the T-pose's own rotations, which keeps
  every global position exact (the reference's 150-iteration IK only re-chooses bone twists);
* each clip is centred on its own first-frame root x/z (the reference uses the T-pose's, which
  only shifts the canonical BVH);

Bones are the file's OFFSETs (as in the reference): position channels of non-root joints are
ignored, in the rest clip too (Truebones T-pose files move some bones away from their OFFSETs).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .features import facing_rotations
from .kinematics import (
    forward_kinematics,
    global_rotations,
    positions_from_global_rotations,
)
from .motion import Motion
from .skeleton import same_topology

if TYPE_CHECKING:  # the character module builds on this one
    from .character import Character

HML_AVG_BONELEN = 0.20921
SPLIT_THRESHOLD = 240
SPLIT_LENGTH = 200
CANONICAL_ROOT_CHANNELS = (
    "Xposition",
    "Yposition",
    "Zposition",
    "Zrotation",
    "Yrotation",
    "Xrotation",
)
CANONICAL_JOINT_CHANNELS = ("Zrotation", "Yrotation", "Xrotation")


class SkeletonMismatchError(ValueError):
    """A clip whose joints differ from its character's rest pose."""


def canonicalize(motion: Motion, rest: Character) -> Motion:
    """The clip in canonical space (spec A.4, clip steps 1-6), as a new ``Motion``.

    Global positions equal the clip's own (aligned on its first frame, centred, scaled,
    grounded) computed with the rest pose's bone vectors.
    """
    return canonicalize_with_positions(motion, rest)[0]


def canonicalize_with_positions(motion: Motion, rest: Character) -> tuple[Motion, np.ndarray]:
    """:func:`canonicalize` plus the canonical global positions (F, J, 3), computed from the
    global rotations already at hand instead of a second FK pass."""
    if not same_topology(motion.names, motion.parents, rest.names, rest.parents):
        raise SkeletonMismatchError(
            f"{motion.source}: joints differ from the rest pose {rest.source} "
            f"({motion.n_joints} vs {len(rest.names)} joints)"
        )
    g_rot = global_rotations(motion.rotations, motion.parents)
    based = g_rot @ np.swapaxes(rest.global_rotations, -1, -2)  # G Q⁰ᵀ: rest-relative
    local = np.empty_like(based)
    local[:, 0] = based[:, 0]
    local[:, 1:] = np.swapaxes(based[:, rest.parents[1:]], -1, -2) @ based[:, 1:]
    leaves = [j for j, k in enumerate(_child_counts(rest.parents)) if k == 0]
    local[:, leaves] = np.eye(3)  # a leaf's own rotation moves nothing

    # Facing of the first frame as it will be drawn (rest bones), so it is exactly +Z after.
    frame0 = rest.offsets.copy()
    frame0[0] = motion.translations[0, 0] * rest.scale
    r = facing_rotations(
        forward_kinematics(local[0], frame0, rest.parents)[1], list(rest.face_joints), rest.yaw_deg
    )
    local[:, 0] = r @ local[:, 0]
    root = (r @ motion.translations[:, 0, :, None])[..., 0]
    root[:, [0, 2]] -= root[0, [0, 2]]
    root *= rest.scale
    root[:, 1] -= rest.ground
    translations = np.repeat(rest.offsets[None], motion.n_frames, axis=0)
    translations[:, 0] = root
    channels = [CANONICAL_ROOT_CHANNELS] + [
        () if j in leaves else CANONICAL_JOINT_CHANNELS for j in range(1, motion.n_joints)
    ]
    canon = motion.replace(
        offsets=rest.offsets.copy(), channels=channels, rotations=local, translations=translations
    )
    positions = positions_from_global_rotations(r @ based, rest.offsets, root, rest.parents)
    return canon, positions


def _child_counts(parents: np.ndarray) -> np.ndarray:
    return np.bincount(parents[1:], minlength=len(parents))


def split_ranges(n_frames: int) -> list[tuple[int, int]]:
    """Slices of a raw clip (spec A.6): 200 frames at a time while more than 240 remain."""
    out, start = [], 0
    while n_frames - start > SPLIT_THRESHOLD:
        out.append((start, start + SPLIT_LENGTH))
        start += SPLIT_LENGTH
    if n_frames - start > 0:
        out.append((start, n_frames))
    return out


def choose_rest_file(paths: list[Path]) -> Path:
    """The rest clip of a character (spec G.2): a ``*tpos*`` file, else idle, else the first."""
    ordered = sorted(paths)
    if not ordered:
        raise ValueError("no BVH files to choose a rest pose from")
    for p in ordered:
        if "tpos" in str(p).lower():
            return p
    for p in ordered:
        if re.match(r"^_*idle", p.name, re.IGNORECASE):
            return p
    return ordered[0]
