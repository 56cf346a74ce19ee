"""Preprocessing and DataModule throughput: shared Truebones folder, the zoo, batch assembly."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from . import Result, rate_result, register, repeat
from .motion import FULL_TRUEBONES_FRAMES, shared_data_dir


def _preprocess_rate(raw: Path, repeats: int, workers: int, label: str) -> Result:
    from ..data.preprocess import preprocess

    frames = []

    def run():
        with tempfile.TemporaryDirectory() as tmp:
            s = preprocess(
                raw, Path(tmp) / "cache", workers=workers, embedder="zeros", progress=False
            )
            frames.append((s.frames, s.job_seconds))

    repeat(run, repeats, warmup=0)
    n = frames[0][0]
    res = rate_result("preprocess", label, n, "frames/s", [s for _, s in frames])
    minutes = FULL_TRUEBONES_FRAMES / res.median / 60
    res.note = (
        f"{n} frames, workers={workers}; full Truebones ({FULL_TRUEBONES_FRAMES} frames) "
        f"≈ {minutes:.1f} min (target < 3 min on 2 cores)"
    )
    return res


@register("preprocess")
def bench_preprocess(repeats: int) -> list[Result]:
    from ..data.datamodule import MotionDataModule
    from ..zoo import ensure_zoo

    repeats = max(3, repeats // 2)
    rows = [_preprocess_rate(shared_data_dir() / "truebones", repeats, 2, "truebones")]
    with tempfile.TemporaryDirectory() as tmp:
        zoo = ensure_zoo(Path(tmp), seed=0)
        rows.append(_preprocess_rate(zoo, repeats, 2, "zoo"))
        dm = MotionDataModule(
            raw_dir=str(zoo), cache_dir=str(Path(tmp) / "cache"), embedder="zeros", batch_size=10
        )
        dm.prepare_data()
        dm.setup()
        loader = dm.train_dataloader()
        n_batches = len(loader)

        def epoch():
            for _ in loader:
                pass

        rows.append(
            rate_result(
                "preprocess",
                "datamodule_batches",
                n_batches,
                "batches/s",
                repeat(epoch, repeats),
                note="batch 10 x 40 frames, zoo, one process (num_workers=0)",
            )
        )
        shutil.rmtree(zoo, ignore_errors=True)
    return rows
