"""Preprocessing again over a cache: up-to-date characters are found before any worker starts
(a worker pool is a fresh interpreter per worker inside a joblib sweep's job), and only the
characters that need it are rebuilt, the same as before."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

import nmb_lightning.data.preprocess as prep
from nmb_lightning.data.preprocess import preprocess


def test_an_up_to_date_cache_starts_no_workers_and_a_stale_one_rebuilds_only_its_part(
    zoo_cache, tmp_path, monkeypatch
):
    cache = tmp_path / "cache"
    shutil.copytree(zoo_cache, cache)
    raw = Path(json.loads((cache / "manifest.json").read_text())["raw_dir"])
    pool = prep.ProcessPoolExecutor
    started = []

    def counted_pool(*args, **kwargs):
        started.append(kwargs.get("max_workers"))
        return pool(*args, **kwargs)

    monkeypatch.setattr(prep, "ProcessPoolExecutor", counted_pool)

    summary = preprocess(raw, cache, workers=2, embedder="zeros", progress=False)
    statuses = {r.name: r.status for r in summary.results}
    assert len(statuses) == 14 and set(statuses.values()) == {"up to date"}
    assert started == []

    wolf = sorted((zoo_cache / "characters" / "Wolf" / "clips").glob("*.npy"))
    for name in ("Wolf", "Goblin"):
        shutil.rmtree(cache / "characters" / name)
    summary = preprocess(raw, cache, workers=2, embedder="zeros", progress=False)
    statuses = {r.name: r.status for r in summary.results}
    assert {n for n, s in statuses.items() if s == "done"} == {"Wolf", "Goblin"}
    assert sum(s == "up to date" for s in statuses.values()) == 12
    assert started == [2]  # the two stale characters went to the workers
    for clip in wolf:
        rebuilt = cache / "characters" / "Wolf" / "clips" / clip.name
        np.testing.assert_array_equal(np.load(rebuilt), np.load(clip))
