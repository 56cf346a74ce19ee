"""From a BVH file to features: the steps every clip goes through, in one place.

``load_bvh`` → ``fix_redundant_root`` → (``canonicalize`` against the character's rest pose)
→ ``extract_features``. :class:`Character` holds what is shared by all clips of a character
(rest pose, face and foot joints), so a folder of clips is processed without re-reading the
rest clip each time.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .canonical import choose_rest_file
from .character import Character, read_clip
from .characters import character_info, foot_joints_for, resolve_face_joints
from .features import extract_features
from .motion import Motion


def motion_features(
    motion: Motion, face_joints: list[int], foot_joints: list[int], yaw_deg: float = 0.0
) -> np.ndarray:
    """Features of a motion taken as it is (no canonicalisation)."""
    _, positions = motion.global_transforms()
    return extract_features(
        positions, motion.rotations, motion.parents, face_joints, foot_joints, yaw_deg=yaw_deg
    )


def bvh_to_features(
    path: str | os.PathLike,
    canonicalize: bool = True,
    rest_path: str | os.PathLike | None = None,
    *,
    character: str | None = None,
    face_joints: list[str] | tuple[str, ...] | None = None,
) -> np.ndarray:
    """Features (T, J, 13), float64, of one BVH clip.

    ``character`` defaults to the file's folder name (the Truebones layout). With
    ``canonicalize=True`` the clip is canonicalised against ``rest_path`` or, by default, the
    rest clip chosen among the ``*.bvh`` files beside it (spec G.2). With ``canonicalize=False``
    the file is taken as already processed (as AnyTop-processed clips are).
    """
    p = Path(path)
    name = character if character is not None else p.parent.name
    motion = read_clip(p)
    try:
        if canonicalize:
            files = list(p.parent.glob("*.bvh"))
            rest_file = Path(rest_path) if rest_path else choose_rest_file(files)
            return Character.from_rest_file(rest_file, name, face_joints).features(motion)
        info = character_info(name)
        face = resolve_face_joints(motion.skeleton, name, face_joints)
        feet = foot_joints_for(motion.skeleton, name)
        return motion_features(motion, face, feet, info.yaw_deg if info else 0.0)
    except ValueError as exc:  # a plain one (too few frames, ...) does not know the file
        if type(exc) is not ValueError or str(p) in str(exc):
            raise
        raise ValueError(f"{p}: {exc}") from None
