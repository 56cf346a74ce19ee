"""Clips of a cache as training samples: per-character z-score, random crops, augmentation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch.utils.data import Dataset

from .augment import add_joint, remove_joints
from .cache import MotionCache
from .collate import Sample
from .stats import normalize

SNAKE_GROUP = "snakes"


@dataclass(frozen=True)
class ClipRef:
    character: str
    stem: str
    n_frames: int


class MotionDataset(Dataset):
    """One item per clip. Training items are random ``crop``-frame windows (the crop start is
    returned so positional encodings can use it); evaluation items start at frame 0.

    ``augment``: probability of a joint-count augmentation (half removal, half insertion).
    """

    def __init__(
        self,
        cache: MotionCache,
        clips: list[ClipRef],
        *,
        crop: int = 40,
        random_crop: bool = True,
        augment: float = 0.0,
        max_joints: int = 143,
        preload: bool = True,
    ):
        self.cache = cache
        self.clips = clips
        self.crop = crop
        self.random_crop = random_crop
        self.augment = augment
        self.max_joints = max_joints
        self._static = {
            name: self._character_arrays(name) for name in sorted({c.character for c in clips})
        }
        self._data = (
            {(c.character, c.stem): cache.load_clip(c.character, c.stem) for c in clips}
            if preload
            else None
        )

    def _character_arrays(self, name: str) -> dict:
        c = self.cache.characters[name]
        return {  # the character's arrays in the forms a sample holds them, made once
            "parents": c.parents,
            "relations": c.relations.astype(np.int64),
            "distances": c.distances.astype(np.int64),
            "rest": c.rest_features,
            "mean": c.mean,
            "std": c.std,
            "names": c.embeddings,
            "chains": c.kinematic_chains,
            "snake": c.group == SNAKE_GROUP,
        }

    def __len__(self) -> int:
        return len(self.clips)

    def n_joints(self, index: int) -> int:
        return len(self._static[self.clips[index].character]["parents"])

    def __getitem__(self, index: int | tuple[int, int]) -> Sample:
        """``index`` or ``(index, seed)``: with a seed (from the sampler) the crop and the
        augmentation are a pure function of it."""
        index, seed = index if isinstance(index, tuple) else (index, None)
        g = torch.Generator().manual_seed(seed) if seed is not None else None
        ref = self.clips[index]
        x = (
            self._data[(ref.character, ref.stem)]
            if self._data is not None
            else self.cache.load_clip(ref.character, ref.stem)
        )
        start = 0
        if self.random_crop and len(x) > self.crop:
            start = int(torch.randint(0, len(x) - self.crop + 1, (), generator=g).item())
        st = self._static[ref.character]
        sample = {
            "motion": x[start : start + self.crop],
            "rest": st["rest"],
            "names": st["names"],
            "mean": st["mean"],
            "std": st["std"],
            "parents": st["parents"],
            "relations": st["relations"],
            "distances": st["distances"],
            "chains": st["chains"],
        }
        if self.augment > 0 and torch.rand((), generator=g).item() < self.augment:
            rng = np.random.default_rng(int(torch.randint(0, 2**31 - 1, (), generator=g).item()))
            if rng.random() < 0.5:
                sample = remove_joints(sample, rng, snake=st["snake"])
            else:
                sample = add_joint(sample, rng, self.max_joints)
        return model_sample(
            sample["motion"],
            sample["rest"],
            sample["names"],
            sample["mean"],
            sample["std"],
            sample["relations"],
            sample["distances"],
            character=ref.character,
            clip=ref.stem,
            crop_start=start,
        )


def model_sample(
    motion: np.ndarray,
    rest: np.ndarray,
    names: np.ndarray,
    mean: np.ndarray,
    std: np.ndarray,
    relations: np.ndarray,
    distances: np.ndarray,
    *,
    character: str,
    clip: str,
    crop_start: int = 0,
    source: str | None = None,
) -> Sample:
    """The sample :func:`~nmb_lightning.data.collate_motion` batches, written in one place for
    training and inference: motion and rest pose z-scored with the character's statistics."""
    return Sample(
        motion=normalize(motion, mean, std).astype(np.float32),
        rest=normalize(rest, mean, std).astype(np.float32),
        names=names,
        mean=mean,
        std=std,
        relations=np.asarray(relations, dtype=np.int64),
        distances=np.asarray(distances, dtype=np.int64),
        crop_start=crop_start,
        character=character,
        clip=clip,
        source=source,
    )
