"""From a BVH file to features: the steps every clip goes through, in one place.

``load_bvh`` → ``fix_redundant_root`` → (``canonicalize`` against the character's rest pose)
→ ``extract_features``. :class:`Character` holds what is shared by all clips of a character
(rest pose, face and foot joints), so a folder of clips is processed without re-reading the
rest clip each time.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from .bvh import load_bvh
from .canonical import (
    RestPose,
    build_rest_pose,
    canonicalize,
    canonicalize_with_positions,
    choose_rest_file,
)
from .characters import character_info, foot_joints_for, resolve_face_joints
from .features import extract_features
from .fixes import fix_redundant_root
from .motion import Motion


def read_clip(path: str | os.PathLike) -> Motion:
    """Load a BVH and apply the structural fixes the dataset pipeline always applies."""
    return fix_redundant_root(load_bvh(path))


@dataclass(frozen=True, eq=False)
class Character:
    """A character's rest pose and the joint roles derived from it."""

    name: str | None
    rest: RestPose

    @classmethod
    def from_rest_clip(
        cls,
        rest: Motion,
        name: str | None = None,
        face_joints: list[str] | tuple[str, ...] | None = None,
        *,
        face_tables: tuple[str, ...] = (),
        group: str | None = None,
    ) -> Character:
        """``face_tables``: extra face-joint TSVs (a dataset's own); ``group`` overrides the
        Truebones table (snakes use every joint as a foot)."""
        info = character_info(name)
        face = resolve_face_joints(rest.skeleton, name, face_joints, tables=face_tables)
        feet = foot_joints_for(rest.skeleton, name, group)
        pose = build_rest_pose(
            rest,
            face,
            feet,
            yaw_deg=info.yaw_deg if info else 0.0,
            grounded=info.grounded if info else True,
        )
        return cls(name, pose)

    @classmethod
    def from_rest_file(
        cls,
        path: str | os.PathLike,
        name: str | None = None,
        face_joints: list[str] | tuple[str, ...] | None = None,
    ) -> Character:
        p = Path(path)
        return _cached_character(
            str(p.resolve()),
            p.stat().st_mtime_ns,
            name,
            tuple(face_joints) if face_joints else None,
        )

    def canonical(self, motion: Motion) -> Motion:
        return canonicalize(motion, self.rest)

    def process(self, motion: Motion, canonical: bool = True) -> tuple[Motion, np.ndarray]:
        """The clip as features are computed from it (canonical unless told otherwise) and its
        features (F-1, J, 13)."""
        if canonical:
            motion, positions = canonicalize_with_positions(motion, self.rest)
        else:
            positions = motion.global_positions()
        feats = extract_features(
            positions,
            motion.rotations,
            motion.parents,
            list(self.rest.face_joints),
            list(self.rest.foot_joints),
            yaw_deg=self.rest.yaw_deg,
        )
        return motion, feats

    def features(self, motion: Motion, canonical: bool = True) -> np.ndarray:
        """Features (F-1, J, 13) of a clip of this character."""
        return self.process(motion, canonical)[1]


@lru_cache(maxsize=64)
def _cached_character(path: str, mtime_ns: int, name, face_joints) -> Character:
    return Character.from_rest_clip(read_clip(path), name, face_joints)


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
