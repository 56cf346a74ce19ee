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
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .features import facing_rotations
from .kinematics import (
    forward_kinematics,
    global_rotations,
    positions_from_global_rotations,
)
from .motion import Motion
from .skeleton import same_topology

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


@dataclass(frozen=True, eq=False)
class RestPose:
    """What canonicalisation needs from a character's rest ("T-pose") clip.

    Attributes:
        names, parents: the topology every clip of the character must share.
        offsets: canonical rest offsets (J, 3); row 0 is the rest root position.
        global_rotations: the aligned T-pose's frame-0 global rotations Q⁰ (J, 3, 3).
        scale: factor applied to raw lengths; ground: height subtracted after scaling.
        face_joints, foot_joints: joint indices; yaw_deg: extra facing yaw (Anaconda).
        source: the rest clip's path.
        facing, raw_offsets: what exporting back to the source files' space needs.
    """

    names: tuple[str, ...]
    parents: np.ndarray
    offsets: np.ndarray
    global_rotations: np.ndarray
    scale: float
    ground: float
    face_joints: tuple[int, ...]
    foot_joints: tuple[int, ...]
    yaw_deg: float = 0.0
    source: str | None = None
    facing: np.ndarray | None = None  # the yaw r (3, 3) that turned the rest file onto +Z
    raw_offsets: np.ndarray | None = None  # the rest file's own OFFSETs (J, 3)


def build_rest_pose(
    tpose: Motion,
    face_joints: list[int],
    foot_joints: list[int],
    *,
    yaw_deg: float = 0.0,
    grounded: bool = True,
) -> RestPose:
    """Align, centre, scale and ground a rest clip (spec A.4 steps 1-6)."""
    rest_bones = np.repeat(tpose.offsets[None], tpose.n_frames, axis=0)
    rest_bones[:, 0] = tpose.translations[:, 0]
    g_rot, g_pos = forward_kinematics(tpose.rotations, rest_bones, tpose.parents)
    r = facing_rotations(g_pos[0], face_joints, yaw_deg)  # (3, 3)
    bones = (r @ (g_pos[0, 1:] - g_pos[0, tpose.parents[1:]])[..., None])[..., 0]
    mean_len = float(np.linalg.norm(bones, axis=-1).mean()) if len(bones) else 0.0
    if not mean_len > 0:
        raise ValueError(f"{tpose.source}: rest pose has zero-length bones only; cannot scale")
    scale = HML_AVG_BONELEN / mean_len
    aligned = np.einsum("ab,fjb->fja", r, g_pos)
    origin = aligned[0, 0].copy()
    origin[1] = 0.0
    scaled = (aligned - origin) * scale
    ground = float(scaled[..., 1].min()) if grounded else 0.0
    offsets = np.zeros((tpose.n_joints, 3))
    offsets[1:] = bones * scale
    offsets[0] = scaled[0, 0] - np.array([0.0, ground, 0.0])
    return RestPose(
        names=tuple(tpose.names),
        parents=tpose.parents.copy(),
        offsets=offsets,
        global_rotations=r @ g_rot[0],
        scale=scale,
        ground=ground,
        face_joints=tuple(face_joints),
        foot_joints=tuple(foot_joints),
        yaw_deg=yaw_deg,
        source=tpose.source,
        facing=r,
        raw_offsets=tpose.offsets.copy(),
    )


def canonicalize(motion: Motion, rest: RestPose) -> Motion:
    """The clip in canonical space (spec A.4, clip steps 1-6), as a new ``Motion``.

    Global positions equal the clip's own (aligned on its first frame, centred, scaled,
    grounded) computed with the rest pose's bone vectors.
    """
    return canonicalize_with_positions(motion, rest)[0]


def canonicalize_with_positions(motion: Motion, rest: RestPose) -> tuple[Motion, np.ndarray]:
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
