"""The processed character: one record from the rest clip to the model's conditions.

A character is made once from its rest clip (spec A.4 steps 1-6, G.2-G.5) and then only grows:
preprocessing adds its rest features and z-score statistics (A.7), blending its joint-name
embeddings and, for a skeleton the model was trained on, the model's statistics. Each stage is
``dataclasses.replace`` of the previous one, so every module passes the same type and the "same
skeleton" question has one answer (:meth:`Character.same_topology`). A character known only
from a checkpoint carries its topology and statistics, not a rest pose.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import torch

from .bvh import load_bvh
from .canonical import HML_AVG_BONELEN, canonicalize, canonicalize_with_positions
from .characters import character_info, foot_joints_for, resolve_face_joints
from .features import extract_features, facing_rotations
from .fixes import fix_redundant_root
from .kinematics import forward_kinematics
from .motion import Motion
from .skeleton import Skeleton, same_topology


@dataclass(frozen=True, eq=False)
class Character:
    """A character's topology, canonical rest pose, joint roles and (once known) statistics.

    Attributes:
        name: the character (folder) name; None for an anonymous rest clip.
        names, parents: the topology every clip of the character shares.
        offsets: canonical rest offsets (J, 3), row 0 the rest root position; None when known
            only from a checkpoint (no rest pose, cannot canonicalise).
        global_rotations: the aligned rest pose's global rotations Q⁰ (J, 3, 3).
        scale: factor applied to raw lengths; ground: height subtracted after scaling.
        face_joints, foot_joints: joint indices; yaw_deg: extra facing yaw (Anaconda).
        source: the rest clip's path (relative to the raw folder in a cache).
        facing, raw_offsets: the yaw that turned the rest file onto +Z and the file's own
            OFFSETs: what exporting back to the source files' space needs.
        group: the Truebones group (``snakes`` makes every joint a foot).
        rest_features: the rest pose's features (J, 13), un-normalised.
        mean, std: z-score statistics (J, 13): the character's own, or the model's.
        embeddings: joint-name embeddings (J, D) of the model's embedder.
        relations, distances: R_S and D_S (J, J) int8 (spec B.2, B.3); kinematic_chains
            (B.6): derived from the topology unless given (an AnyTop import keeps AnyTop's).
    """

    name: str | None
    names: tuple[str, ...]
    parents: np.ndarray
    offsets: np.ndarray | None = None
    global_rotations: np.ndarray | None = None
    scale: float = 1.0
    ground: float = 0.0
    face_joints: tuple[int, ...] = ()
    foot_joints: tuple[int, ...] = ()
    yaw_deg: float = 0.0
    source: str | None = None
    facing: np.ndarray | None = None
    raw_offsets: np.ndarray | None = None
    group: str = "unknown"
    rest_features: np.ndarray | None = None
    mean: np.ndarray | None = None
    std: np.ndarray | None = None
    embeddings: np.ndarray | None = None
    relations: np.ndarray | None = None
    distances: np.ndarray | None = None
    kinematic_chains: list[list[int]] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "parents", np.asarray(self.parents, dtype=np.int64))
        object.__setattr__(self, "face_joints", tuple(int(j) for j in self.face_joints))
        object.__setattr__(self, "foot_joints", tuple(int(j) for j in self.foot_joints))
        if self.parents.shape != (len(self.names),):
            raise ValueError(
                f"character {self.name}: {len(self.names)} joint names, parents "
                f"{self.parents.shape}"
            )
        if self.relations is None or self.distances is None or self.kinematic_chains is None:
            offsets = self.offsets if self.offsets is not None else np.zeros((self.n_joints, 3))
            topology = Skeleton(self.names, self.parents, offsets)
            if self.relations is None:
                object.__setattr__(self, "relations", topology.relations().astype(np.int8))
            if self.distances is None:
                object.__setattr__(self, "distances", topology.distances().astype(np.int8))
            if self.kinematic_chains is None:
                object.__setattr__(self, "kinematic_chains", topology.kinematic_chains())

    # --- made from a rest clip ------------------------------------------------------------------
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
        """Align, centre, scale and ground a rest clip (spec A.4 steps 1-6) with the joint
        roles resolved for ``name`` (``face_tables``: a dataset's own face-joint TSVs;
        ``group`` overrides the Truebones table: snakes use every joint as a foot)."""
        info = character_info(name)
        face = resolve_face_joints(rest.skeleton, name, face_joints, tables=face_tables)
        feet = foot_joints_for(rest.skeleton, name, group)
        yaw_deg = info.yaw_deg if info else 0.0
        rest_bones = np.repeat(rest.offsets[None], rest.n_frames, axis=0)
        rest_bones[:, 0] = rest.translations[:, 0]
        g_rot, g_pos = forward_kinematics(rest.rotations, rest_bones, rest.parents)
        r = facing_rotations(g_pos[0], face, yaw_deg)  # (3, 3)
        bones = (r @ (g_pos[0, 1:] - g_pos[0, rest.parents[1:]])[..., None])[..., 0]
        mean_len = float(np.linalg.norm(bones, axis=-1).mean()) if len(bones) else 0.0
        if not mean_len > 0:
            raise ValueError(f"{rest.source}: rest pose has zero-length bones only; cannot scale")
        scale = HML_AVG_BONELEN / mean_len
        aligned = np.einsum("ab,fjb->fja", r, g_pos)
        origin = aligned[0, 0].copy()
        origin[1] = 0.0
        scaled = (aligned - origin) * scale
        ground = float(scaled[..., 1].min()) if (info.grounded if info else True) else 0.0
        offsets = np.zeros((rest.n_joints, 3))
        offsets[1:] = bones * scale
        offsets[0] = scaled[0, 0] - np.array([0.0, ground, 0.0])
        return cls(
            name,
            tuple(rest.names),
            rest.parents.copy(),
            offsets=offsets,
            global_rotations=r @ g_rot[0],
            scale=scale,
            ground=ground,
            face_joints=tuple(face),
            foot_joints=tuple(feet),
            yaw_deg=yaw_deg,
            source=rest.source,
            facing=r,
            raw_offsets=rest.offsets.copy(),
            group=group if group is not None else (info.group if info else "unknown"),
        )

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

    def replace(self, **changes) -> Character:
        """This character with some fields changed (statistics, embeddings, ...)."""
        return dataclasses.replace(self, **changes)

    # --- topology -------------------------------------------------------------------------------
    @property
    def n_joints(self) -> int:
        return len(self.names)

    def matches(self, names: list[str] | tuple[str, ...], parents) -> bool:
        """The same joints in the same order with the same parents (:func:`same_topology`)."""
        return same_topology(self.names, self.parents, names, parents)

    def same_topology(self, other: Character) -> bool:
        return self.matches(other.names, other.parents)

    # --- clips of this character ----------------------------------------------------------------
    def canonical(self, motion: Motion) -> Motion:
        return canonicalize(motion, self)

    def process(self, motion: Motion, canonical: bool = True) -> tuple[Motion, np.ndarray]:
        """The clip as features are computed from it (canonical unless told otherwise) and its
        features (F-1, J, 13)."""
        if canonical:
            if self.global_rotations is None or self.offsets is None:
                raise ValueError(
                    f"character {self.name}: no rest pose to canonicalise against (made from "
                    f"{self.source or 'a checkpoint'})"
                )
            motion, positions = canonicalize_with_positions(motion, self)
        else:
            positions = motion.global_positions()
        feats = extract_features(
            positions,
            motion.rotations,
            motion.parents,
            list(self.face_joints),
            list(self.foot_joints),
            yaw_deg=self.yaw_deg,
        )
        return motion, feats

    def features(self, motion: Motion, canonical: bool = True) -> np.ndarray:
        """Features (F-1, J, 13) of a clip of this character."""
        return self.process(motion, canonical)[1]

    # --- a checkpoint's record: topology and statistics -----------------------------------------
    def to_checkpoint(self) -> dict:
        """What a checkpoint keeps of a trained character (plain data: ``weights_only`` loads
        it): its topology and statistics, in the format every checkpoint has used."""
        return {
            "joint_names": list(self.names),
            "parents": [int(p) for p in self.parents],
            "mean": torch.from_numpy(np.asarray(self.mean, np.float32)),
            "std": torch.from_numpy(np.asarray(self.std, np.float32)),
        }

    @classmethod
    def from_checkpoint(cls, name: str, d: Mapping) -> Character:
        def arr(v) -> np.ndarray:
            v = v.numpy() if hasattr(v, "numpy") else np.asarray(v)
            return np.asarray(v, dtype=np.float32)

        names, parents = tuple(d["joint_names"]), [int(p) for p in d["parents"]]
        return cls(name, names, parents, mean=arr(d["mean"]), std=arr(d["std"]))


def read_clip(path: str | os.PathLike) -> Motion:
    """Load a BVH and apply the structural fixes the dataset pipeline always applies."""
    return fix_redundant_root(load_bvh(path))


@lru_cache(maxsize=64)
def _cached_character(path: str, mtime_ns: int, name, face_joints) -> Character:
    return Character.from_rest_clip(read_clip(path), name, face_joints)
