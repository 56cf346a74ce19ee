"""What a checkpoint carries so that inference needs nothing else: the network's config, the
diffusion and conditioning settings, and each trained character's topology and normalisation
(a :class:`~nmb_lightning.motion.Character` without a rest pose).

One typed record, written by training (under the checkpoint's ``"nmb"`` key) and read by every
inference entry point; its defaults live here only. It is stored as plain data (lists, numbers,
strings, tensors) so checkpoints load with ``torch.load(weights_only=True)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields

from ..motion import Character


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
    characters: dict[str, Character] = field(default_factory=dict)  # topology + statistics
    source: dict = field(default_factory=dict)  # e.g. a converted reference checkpoint's file

    def to_dict(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["characters"] = {n: c.to_checkpoint() for n, c in self.characters.items()}
        return out

    @classmethod
    def from_dict(cls, d: Mapping) -> InferenceConfig:
        """Also reads the plain dicts of earlier checkpoints (no characters: they need their
        training cache, as they always did)."""
        known = {f.name for f in fields(cls)}
        kw = {k: v for k, v in d.items() if k in known and v is not None}
        kw["characters"] = {
            n: Character.from_checkpoint(n, c) for n, c in (d.get("characters") or {}).items()
        }
        return cls(**kw)


def trained_stats(
    characters: Mapping[str, Character],
    name: str,
    joint_names: list[str] | tuple[str, ...],
    parents,
) -> Character | None:
    """The training statistics of a skeleton: by character name, else the one trained
    character with exactly these joints and parents; None for an unseen skeleton."""
    c = characters.get(name)
    if c is not None and c.matches(joint_names, parents):
        return c
    hits = [c for c in characters.values() if c.matches(joint_names, parents)]
    return hits[0] if len(hits) == 1 else None


__all__ = ["InferenceConfig", "trained_stats"]
