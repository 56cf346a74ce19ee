"""Preprocessing and DataModule throughput: shared Truebones folder, the zoo, batch assembly."""

from __future__ import annotations

import multiprocessing
import shutil
import tempfile
from pathlib import Path

from . import Result, rate_result, register, repeat, time_result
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
    from ..data.preprocess import preprocess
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

        def check():  # what every training job pays at its start on a prepared data folder
            preprocess(zoo, Path(tmp) / "cache", workers=2, embedder="zeros", progress=False)

        rows.append(
            time_result(
                "preprocess",
                "uptodate_check",
                repeat(check, repeats),
                note="the zoo's cache, already up to date, checked again with workers=2",
            )
        )
        # where new processes start fresh interpreters (a joblib sweep's loky worker, spawn):
        # a worker pool here would cost seconds (2.5 s at a28a2da), so the check starts none
        default = multiprocessing.get_start_method()
        multiprocessing.set_start_method("forkserver", force=True)
        try:
            seconds = repeat(check, repeats)
        finally:
            multiprocessing.set_start_method(default, force=True)
        rows.append(
            time_result(
                "preprocess",
                "uptodate_check_forkserver",
                seconds,
                note="the same check with multiprocessing's start method set to forkserver",
            )
        )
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
