"""The LightningDataModule over mixed topologies: cache → balanced crops → padded batches."""

from __future__ import annotations

import functools
import os
import warnings
from pathlib import Path

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader

from ..utils.fs import file_lock
from .cache import MotionCache, open_cache
from .collate import collate_motion
from .dataset import ClipRef, MotionDataset
from .preprocess import preprocess, select_subset
from .sampler import BalancedSampler, BucketBatchSampler


class ResumableLoader(DataLoader):
    """A DataLoader Lightning treats as resumable: its position is restored by the DataModule
    from the trainer's step count (see ``MotionDataModule._resume_mid_epoch``)."""

    def state_dict(self) -> dict:
        return {}

    def load_state_dict(self, state: dict) -> None:
        return None


def default_data_dir() -> Path:
    return Path(os.environ.get("NMB_DATA_DIR", Path.home() / ".cache" / "nmb_lightning"))


def split_clips(clips: list[ClipRef], val_fraction: float, seed: int) -> tuple[list, list]:
    """Split by clip, per character, with a fixed seed; every character keeps a training clip."""
    rng = np.random.default_rng(seed)
    train, val = [], []
    by_char: dict[str, list[ClipRef]] = {}
    for c in clips:
        by_char.setdefault(c.character, []).append(c)
    for name in sorted(by_char):
        items = sorted(by_char[name], key=lambda c: c.stem)
        n_val = min(int(round(val_fraction * len(items))), len(items) - 1)
        order = rng.permutation(len(items))
        val += [items[i] for i in order[:n_val]]
        train += [items[i] for i in order[n_val:]]
    return train, val


class MotionDataModule(L.LightningDataModule):
    """Training data from a preprocessed cache, built on first use from ``raw_dir``.

    ``raw_dir="zoo"`` (the default) generates the procedural zoo; any BVH folder works.
    ``cache_dir`` defaults to ``<data_dir>/cache/<raw folder name>``. The trainer must run with
    ``use_distributed_sampler=False``: the sampler shards by rank itself.
    """

    def __init__(
        self,
        raw_dir: str | None = "zoo",
        cache_dir: str | None = None,
        data_dir: str | None = None,
        zoo_seed: int = 0,
        subset: str = "all",
        embedder: str = "minilm",
        batch_size: int = 10,
        crop: int = 40,
        min_frames: int = 20,
        val_fraction: float = 0.1,
        seed: int = 0,
        num_workers: int = 0,
        balanced: bool = True,
        augment: float = 0.0,
        bucket: bool = False,
        temporal_window: int = 31,
        tpose_row: str = "self",
        max_joints: int = 143,
        preprocess_workers: int = 1,
        pin_memory: bool = False,
        drop_last: bool = True,
        epoch_size: int | None = None,
    ):
        super().__init__()
        self.save_hyperparameters()
        self.data_dir = Path(data_dir).expanduser() if data_dir else default_data_dir()
        name = "zoo" if raw_dir == "zoo" else Path(str(raw_dir or "data")).name
        self.cache_dir = (
            Path(cache_dir).expanduser() if cache_dir else (self.data_dir / "cache" / name)
        )
        self.cache: MotionCache | None = None
        self.train_set: MotionDataset | None = None
        self.val_set: MotionDataset | None = None

    def prepare_data(self) -> None:
        """Generate the zoo and (re)build the cache when needed; a no-op when up to date."""
        h = self.hparams
        if h.raw_dir is None:
            return
        raw = Path(str(h.raw_dir)).expanduser()
        # One job at a time generates or rebuilds (parallel sweep jobs share the data folder);
        # the others wait and then find it up to date.
        with file_lock(Path(self.data_dir) / ".prepare.lock"):
            if h.raw_dir == "zoo":
                from ..zoo import ensure_zoo

                raw = ensure_zoo(self.data_dir, h.zoo_seed)
            # A cache in the default location is ours to manage: one made by other settings or
            # another cache version is rebuilt. A cache the user named is never overwritten.
            preprocess(
                raw,
                self.cache_dir,
                workers=h.preprocess_workers,
                embedder=h.embedder,
                progress=False,
                overwrite=h.cache_dir is None,
            )

    def setup(self, stage: str | None = None) -> None:
        if self.cache is not None:
            return
        h = self.hparams
        # every file's digest against the manifest before training reads any of it
        self.cache = open_cache(self.cache_dir, expect={"embedder": h.embedder}, verify="digest")
        groups = {n: r.group for n, r in self.cache.characters.items()}
        names = select_subset(sorted(self.cache.characters), groups, h.subset)
        too_big = [n for n in names if self.cache.characters[n].n_joints > h.max_joints]
        if too_big:
            warnings.warn(
                f"skipping characters with more than {h.max_joints} joints: {', '.join(too_big)}",
                stacklevel=2,
            )
        clips = [
            ClipRef(n, c.stem, c.n_frames)
            for n in names
            if n not in too_big
            for c in self.cache.clips[n]
            if c.n_frames >= h.min_frames
        ]
        if not clips:
            raise ValueError(
                f"{self.cache_dir}: no clip of at least {h.min_frames} frames in "
                f"subset {h.subset!r}"
            )
        train, val = split_clips(clips, h.val_fraction, h.seed)
        kw = dict(crop=h.crop, max_joints=h.max_joints)
        self.train_set = MotionDataset(self.cache, train, random_crop=True, augment=h.augment, **kw)
        self.val_set = MotionDataset(self.cache, val, random_crop=False, **kw) if val else None

    @property
    def embedding_dim(self) -> int:
        assert self.cache is not None, "call setup() first"
        return self.cache.embedding_dim

    def _collate(self):
        return functools.partial(
            collate_motion, window=self.hparams.temporal_window, tpose_row=self.hparams.tpose_row
        )

    def _rank(self) -> tuple[int, int]:
        trainer = getattr(self, "trainer", None)
        return (trainer.global_rank, trainer.world_size) if trainer is not None else (0, 1)

    def train_dataloader(self) -> DataLoader:
        h = self.hparams
        rank, world = self._rank()
        ds = self.train_set
        sampler = BalancedSampler(
            [c.character for c in ds.clips],
            h.seed,
            rank,
            world,
            balanced=h.balanced,
            epoch_size=h.epoch_size,
        )
        # Its own generator: creating an iterator must not draw from the global RNG, which the
        # training step uses (and checkpoints restore) for noise and timesteps.
        common = dict(
            num_workers=h.num_workers,
            collate_fn=self._collate(),
            pin_memory=h.pin_memory,
            persistent_workers=h.num_workers > 0,
            generator=torch.Generator().manual_seed(h.seed + rank),
        )
        if h.bucket:
            batches = BucketBatchSampler(
                sampler,
                [ds.n_joints(i) for i in range(len(ds))],
                h.batch_size,
                drop_last=h.drop_last,
                seed=h.seed + rank,
            )
            loader = ResumableLoader(ds, batch_sampler=batches, **common)
            self._resume_mid_epoch(len(loader), batches.skip_next)
            return loader
        drop = h.drop_last and len(sampler) >= h.batch_size
        loader = ResumableLoader(
            ds, batch_size=h.batch_size, sampler=sampler, drop_last=drop, **common
        )
        self._resume_mid_epoch(len(loader), lambda n: sampler.skip_next(n * h.batch_size))
        return loader

    def _resume_mid_epoch(self, n_batches: int, skip) -> None:
        """After resuming from a mid-epoch checkpoint, skip the batches that epoch already used
        (the sampler is seeded per epoch, so the rest of the epoch is exactly as it would have
        been)."""
        trainer = getattr(self, "trainer", None)
        if trainer is None or not n_batches or trainer.global_step == 0:
            return
        done = trainer.global_step - trainer.current_epoch * n_batches
        if 0 < done < n_batches:
            skip(done)

    def val_dataloader(self) -> DataLoader | list:
        if self.val_set is None:
            return []
        h = self.hparams
        return DataLoader(
            self.val_set,
            batch_size=h.batch_size,
            shuffle=False,
            num_workers=h.num_workers,
            collate_fn=self._collate(),
            generator=torch.Generator().manual_seed(h.seed),
        )
