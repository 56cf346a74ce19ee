"""What a checkpoint carries so that inference needs nothing else: the network's config, the
diffusion and conditioning settings, and each trained character's normalisation.

One typed record, written by training (under the checkpoint's ``"nmb"`` key) and read by every
inference entry point; its defaults live here only. It is stored as plain data (lists, numbers,
strings, tensors) so checkpoints load with ``torch.load(weights_only=True)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields

import numpy as np
import torch

from ..motion.skeleton import same_topology


@dataclass(frozen=True)
class TrainedCharacter:
    """A trained character's skeleton signature and z-score statistics (J, 13): what a raw BVH
    of that character needs to be normalised as the model was trained."""

    joint_names: tuple[str, ...]
    parents: tuple[int, ...]
    mean: np.ndarray
    std: np.ndarray

    def matches(self, joint_names: list[str] | tuple[str, ...], parents) -> bool:
        return same_topology(joint_names, parents, self.joint_names, self.parents)

    @classmethod
    def from_record(cls, rec) -> TrainedCharacter:
        """From a cache's character record (``joint_names`` and its ``arrays``)."""
        a = rec.arrays
        return cls(tuple(rec.joint_names), tuple(int(p) for p in a["parents"]), a["mean"], a["std"])

    def to_dict(self) -> dict:
        return {
            "joint_names": list(self.joint_names),
            "parents": list(self.parents),
            "mean": torch.from_numpy(np.asarray(self.mean, np.float32)),
            "std": torch.from_numpy(np.asarray(self.std, np.float32)),
        }

    @classmethod
    def from_dict(cls, d: Mapping) -> TrainedCharacter:
        def arr(v) -> np.ndarray:
            return (v.numpy() if isinstance(v, torch.Tensor) else np.asarray(v)).astype(np.float32)

        return cls(
            tuple(d["joint_names"]),
            tuple(int(p) for p in d["parents"]),
            arr(d["mean"]),
            arr(d["std"]),
        )


@dataclass
class InferenceConfig:
    """The inference contract of a checkpoint (see the module docstring)."""

    net: dict
    diffusion_steps: int = 100
    embedder: str = "minilm"  # joint-name embedder of the training cache
    temporal_window: int = 31
    tpose_row: str = "self"
    max_joints: int = 143
    cache_dir: str | None = None  # the training cache, where it was (an override wins)
    data_dir: str | None = None
    code_version: str = ""
    characters: dict[str, TrainedCharacter] = field(default_factory=dict)
    source: dict = field(default_factory=dict)  # e.g. a converted reference checkpoint's file

    def to_dict(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["characters"] = {n: c.to_dict() for n, c in self.characters.items()}
        return out

    @classmethod
    def from_dict(cls, d: Mapping) -> InferenceConfig:
        """Also reads the plain dicts of earlier checkpoints (no characters: they need their
        training cache, as they always did)."""
        known = {f.name for f in fields(cls)}
        kw = {k: v for k, v in d.items() if k in known and v is not None}
        kw["characters"] = {
            n: TrainedCharacter.from_dict(c) for n, c in (d.get("characters") or {}).items()
        }
        return cls(**kw)


def trained_stats(
    characters: Mapping[str, TrainedCharacter],
    name: str,
    joint_names: list[str] | tuple[str, ...],
    parents,
) -> TrainedCharacter | None:
    """The training statistics of a skeleton: by character name, else the one trained
    character with exactly these joints and parents; None for an unseen skeleton."""
    c = characters.get(name)
    if c is not None and c.matches(joint_names, parents):
        return c
    hits = [c for c in characters.values() if c.matches(joint_names, parents)]
    return hits[0] if len(hits) == 1 else None


__all__ = ["TrainedCharacter", "InferenceConfig", "trained_stats"]
