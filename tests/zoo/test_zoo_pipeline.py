"""The embedded default: the zoo generates once, preprocesses like real BVH and loads."""

from __future__ import annotations

import torch

from nmb_lightning.data.datamodule import MotionDataModule
from nmb_lightning.zoo.folder import ensure_zoo


def test_zoo_generates_preprocesses_and_loads(tmp_path):
    raw = ensure_zoo(tmp_path, seed=0)
    marker = (raw / "zoo.json").stat().st_mtime_ns
    assert ensure_zoo(tmp_path, seed=0) == raw  # generated on first use only
    assert (raw / "zoo.json").stat().st_mtime_ns == marker
    dm = MotionDataModule(
        raw_dir="zoo", data_dir=str(tmp_path), embedder="zeros", batch_size=8, bucket=True
    )
    dm.prepare_data()
    dm.setup()
    cache = dm.cache
    assert len(cache.characters) >= 12
    assert "ground_truth" not in cache.characters  # only the characters its table lists
    groups = {r.group for r in cache.characters.values()}
    assert {"bipeds", "quadrupeds", "millipeds", "snakes", "flying"} <= groups
    snakes = [r for r in cache.characters.values() if r.group == "snakes"]
    assert all(len(r.foot_joints) == r.n_joints for r in snakes)  # every joint is a foot
    sizes = [r.n_joints for r in cache.characters.values()]
    assert min(sizes) <= 12 and max(sizes) >= 55
    batch = next(iter(dm.train_dataloader()))
    assert batch.motion.shape[0] == 8 and torch.isfinite(batch.motion).all()
    spread = batch.n_joints.max() - batch.n_joints.min()
    assert spread < max(sizes) - min(sizes)  # bucketing groups similar skeletons


def test_a_zoo_of_an_older_generator_is_regenerated(tmp_path, capsys):
    import json

    from nmb_lightning.zoo.folder import ZOO_MARKER, zoo_raw_dir
    from nmb_lightning.zoo.generate import VERSION

    old = zoo_raw_dir(tmp_path, seed=0)
    old.mkdir(parents=True)
    (old / ZOO_MARKER).write_text(json.dumps({"version": VERSION - 1}))
    (old / "stale.bvh").write_text("from the old generator")
    raw = ensure_zoo(tmp_path, seed=0)
    assert json.loads((raw / ZOO_MARKER).read_text())["version"] == VERSION
    assert not (raw / "stale.bvh").exists() and "regenerating" in capsys.readouterr().out
