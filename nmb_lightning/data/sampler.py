"""Character-balanced sampling and joint-count bucketing, both aware of distributed ranks.

Every character gets the same total weight, split evenly over its clips (spec D.5), and every
clip can be drawn (the reference's sampler never drew its longest clips). Each rank draws its
own share with a generator seeded from (seed, epoch, rank), so DDP needs no wrapper: the
trainer runs with ``use_distributed_sampler=False``. Each drawn index comes with a per-item seed
for the dataset's random crop and augmentation, so a batch is a pure function of (seed, epoch,
position): resumed runs and any number of workers see exactly the same data.
"""

from __future__ import annotations

from collections.abc import Iterator

import torch
from torch.utils.data import Sampler


def balanced_weights(characters: list[str]) -> torch.Tensor:
    counts: dict[str, int] = {}
    for c in characters:
        counts[c] = counts.get(c, 0) + 1
    n_chars = len(counts)
    return torch.tensor([1.0 / (n_chars * counts[c]) for c in characters], dtype=torch.double)


class BalancedSampler(Sampler[tuple[int, int]]):
    """Weighted sampling with replacement; ``epoch_size`` (default ``len(dataset)``) draws per
    epoch over all ranks.
    Yields ``(index, item_seed)``; Lightning calls :meth:`set_epoch` every epoch."""

    def __init__(
        self,
        characters: list[str],
        seed: int = 0,
        rank: int = 0,
        world_size: int = 1,
        balanced: bool = True,
        epoch_size: int | None = None,
    ):
        self.weights = (
            balanced_weights(characters)
            if balanced
            else torch.ones(len(characters), dtype=torch.double)
        )
        self.seed, self.rank, self.world_size = seed, rank, world_size
        self.epoch = 0
        self.num_samples = max(1, (epoch_size or len(characters)) // world_size)
        self._skip = 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def skip_next(self, items: int) -> None:
        """Drop the first ``items`` draws of the next iteration (mid-epoch resume)."""
        self._skip = items

    def __len__(self) -> int:
        return self.num_samples

    def __iter__(self) -> Iterator[tuple[int, int]]:
        g = torch.Generator().manual_seed(self.seed * 1_000_003 + self.epoch * 7919 + self.rank)
        idx = torch.multinomial(self.weights, self.num_samples, replacement=True, generator=g)
        seeds = torch.randint(0, 2**31 - 1, (self.num_samples,), generator=g)
        skip, self._skip = self._skip, 0
        return iter(list(zip(idx.tolist(), seeds.tolist(), strict=True))[skip:])


class BucketBatchSampler(Sampler[list[tuple[int, int]]]):
    """Groups drawn indices into batches of similar joint counts (less padding per batch):
    sort each pool of ``pool`` batches by joint count, cut, and shuffle the batches."""

    def __init__(
        self,
        sampler: Sampler[int],
        n_joints: list[int],
        batch_size: int,
        pool: int = 50,
        drop_last: bool = True,
        seed: int = 0,
    ):
        self.sampler, self.n_joints = sampler, n_joints
        self.batch_size, self.pool, self.drop_last, self.seed = batch_size, pool, drop_last, seed
        self._epoch = 0
        self._skip = 0

    def skip_next(self, batches: int) -> None:
        self._skip = batches

    def set_epoch(self, epoch: int) -> None:
        self._epoch = epoch
        if hasattr(self.sampler, "set_epoch"):
            self.sampler.set_epoch(epoch)

    def __len__(self) -> int:
        n = len(self.sampler)  # type: ignore[arg-type]
        return n // self.batch_size if self.drop_last else -(-n // self.batch_size)

    def __iter__(self) -> Iterator[list[tuple[int, int]]]:
        g = torch.Generator().manual_seed(self.seed + self._epoch)
        indices = list(self.sampler)
        chunk = self.batch_size * self.pool
        batches: list[list[tuple[int, int]]] = []
        for s in range(0, len(indices), chunk):
            part = sorted(indices[s : s + chunk], key=lambda i: self.n_joints[i[0]])
            batches += [part[k : k + self.batch_size] for k in range(0, len(part), self.batch_size)]
        if self.drop_last:
            batches = [b for b in batches if len(b) == self.batch_size]
        order = torch.randperm(len(batches), generator=g).tolist()
        skip, self._skip = self._skip, 0
        for k in order[skip:]:
            yield batches[k]
