"""Learning is real: a small model overfits one clip, its validation loss falling over 5x.

One layer and two crops a step (the cheapest setting found that clears 5x with room: 8.1x in
320 steps, 47 s on one thread of the 2-core VM, where two layers and four crops took 99 s for
6.7x in 160 steps; local measurements of 2026-12-25)."""

from __future__ import annotations

import shutil

import torch

from nmb_lightning.data.collate import collate_motion
from nmb_lightning.data.datamodule import MotionDataModule
from nmb_lightning.data.preprocess import preprocess
from nmb_lightning.lit import NMBLitModule
from nmb_lightning.model import build_model

from ..conftest import requires_shared

STEPS = 320
CROPS = 2


@requires_shared
def test_overfits_one_clip(shared_data, tmp_path):
    raw = tmp_path / "raw" / "Goat"
    raw.mkdir(parents=True)
    shutil.copy(shared_data / "truebones/Goat/Goat___HeadButt_395.bvh", raw)
    preprocess(raw.parent, tmp_path / "cache", embedder="zeros", progress=False)
    dm = MotionDataModule(
        raw_dir=None, cache_dir=str(tmp_path / "cache"), embedder="zeros", val_fraction=0.0
    )
    dm.setup()
    torch.manual_seed(0)
    module = NMBLitModule(
        build_model(dm.embedding_dim, d=64, layers=1, heads=4, ffn=256, dropout=0.0),
        optimizer=lambda params: torch.optim.AdamW(params, lr=6e-3),
    )
    ds = dm.train_set
    ds.random_crop = False
    val = collate_motion([ds[0]] * 4)  # the clip's first 40 frames, fixed noise and timesteps

    def val_loss() -> float:
        module.eval()
        with torch.no_grad():
            return module.losses(val, torch.Generator().manual_seed(7))["loss"].item()

    opt = module.configure_optimizers()
    first = val_loss()
    ds.random_crop = True
    module.train()
    for step in range(STEPS):
        batch = collate_motion([ds[(0, CROPS * step + k)] for k in range(CROPS)])  # random crops
        loss = module.losses(batch)["loss"]
        opt.zero_grad()
        loss.backward()
        opt.step()
    ds.random_crop = False
    last = val_loss()
    print(
        f"overfit one clip: val loss {first:.4f} -> {last:.4f} ({first / last:.1f}x) in "
        f"{STEPS} steps"
    )
    assert last < first / 5
