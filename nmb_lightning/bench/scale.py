"""How the pipeline grows with the dataset (issue 27): a generated corpus of 70, 300 and 1,200
clips, and at each size preprocessing (wall time, cache size), the DataModule's start-up, one
training epoch of the CPU recipe (wall time, peak RSS) and an evaluation (wall time, peak RSS).

The corpus is several zoo seeds side by side, each seed's 14 characters renamed
``<Name>_s<seed>`` (14 characters and 70 clips per seed; 1,200 clips: 240 characters, more
per clip than the real Truebones Zoo's ~70 characters of ~17 clips, so per-character costs weigh
more here than there). Training and evaluation run as the commands do, each in its own process
(its peak RSS its own): ``experiment=zoo_smooth`` for one epoch, then ``evaluate`` on that
checkpoint (in-skeleton, the first 14 pairs of one per character, 2 steps: the same work at
every size, so what grows is what the cache's size costs). ``NMB_BENCH_SCALE`` picks the sizes
(default ``70,300,1200``). Growth is read from the per-clip figures: flat is linear.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from . import Result, register

SIZES = (70, 300, 1200)
EVAL_PAIRS = 14  # the same work at every size: what grows is loading the cache
_RSS = "NMB_BENCH_PEAK_RSS_KB"  # what the wrapped command prints last on stderr


def corpus(root: Path, n_clips: int) -> Path:
    """``n_clips`` motion clips (plus a T-pose per character) from zoo seeds 0, 1, …, each
    seed's characters renamed, with the dataset tables that name them."""
    from ..zoo.generate import generate_zoo

    raw = root / f"corpus_{n_clips}"
    raw.mkdir(parents=True)
    faces, groups, clips, seed = [], [], 0, 0
    while clips < n_clips:
        gen = root / f"seed_{seed}"
        if not gen.exists():
            generate_zoo(gen, seed=seed)
        face_rows = (gen / "face_joints.tsv").read_text().splitlines()[1:]
        group_rows = dict(
            ln.split("\t") for ln in (gen / "characters.tsv").read_text().splitlines()[1:]
        )
        for row in face_rows:
            name, *cols = row.split("\t")
            if clips >= n_clips:
                break
            new = f"{name}_s{seed}"
            files = sorted((gen / name).glob("*.bvh"))
            motions = [f for f in files if "tpos" not in f.name.lower()][: n_clips - clips]
            rests = [f for f in files if "tpos" in f.name.lower()]
            (raw / new).mkdir()
            for f in rests + motions:
                shutil.copyfile(f, raw / new / f.name)
            clips += len(motions)
            faces.append("\t".join([new, *cols]))
            groups.append(f"{new}\t{group_rows[name]}")
        seed += 1
    (raw / "face_joints.tsv").write_text(
        "character\tr_hip\tl_hip\tr_shoulder\tl_shoulder\n" + "\n".join(faces) + "\n"
    )
    (raw / "characters.tsv").write_text("character\tgroup\n" + "\n".join(groups) + "\n")
    return raw


def _timed_command(args: list[str], cwd: Path) -> tuple[float, float]:
    """(wall seconds, peak RSS MB) of ``python -m <args>`` in a fresh process."""
    code = (
        "import resource, runpy, sys\n"
        f"sys.argv = {args!r}\n"
        "try:\n"
        "    runpy.run_module(sys.argv[0], run_name='__main__')\n"
        "except SystemExit as e:\n"
        "    if e.code not in (None, 0): raise\n"
        "finally:\n"
        "    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
        f"    print('{_RSS}', peak, file=sys.stderr)\n"
    )
    env = {**os.environ, "WANDB_MODE": "offline", "WANDB_SILENT": "true"}
    t0 = time.perf_counter()
    res = subprocess.run(
        [sys.executable, "-c", code], cwd=cwd, env=env, capture_output=True, text=True
    )
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed:\n{res.stderr[-3000:]}")
    kb = [ln.split()[1] for ln in res.stderr.splitlines() if ln.startswith(_RSS)]
    return wall, float(kb[-1]) / 1024


def _du(path: Path) -> float:
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file()) / 2**20


def measure(root: Path, n_clips: int, threads: int = 2) -> dict[str, float]:
    """Every figure of one corpus size."""
    from ..data.datamodule import MotionDataModule
    from ..data.preprocess import preprocess

    raw = corpus(root, n_clips)
    cache = root / f"cache_{n_clips}"
    t0 = time.perf_counter()
    summary = preprocess(raw, cache, workers=threads, embedder="zeros", progress=False)
    prep_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    dm = MotionDataModule(raw_dir=None, cache_dir=str(cache), embedder="zeros", batch_size=8)
    dm.setup()
    setup_s = time.perf_counter() - t0
    steps = len(dm.train_dataloader())
    run = root / f"run_{n_clips}"
    train_s, train_mb = _timed_command(
        [
            "nmb_lightning.train",
            "experiment=zoo_smooth",
            f"data.cache_dir={cache}",
            "data.raw_dir=null",
            "data.embedder=zeros",
            f"trainer.max_steps={steps}",  # one epoch (the schedule needs its length)
            f"trainer.val_check_interval={steps}",
            f"model.scheduler.warmup_steps={min(200, steps // 4)}",
            f"threads={threads}",
            f"hydra.run.dir={run}",
        ],
        root,
    )
    eval_s, eval_mb = _timed_command(
        [
            "nmb_lightning.evaluate",
            f"ckpt_path={run / 'checkpoints' / 'last.ckpt'}",
            f"cache_dir={cache}",
            "settings=[in_skel]",
            "methods=[ours_ddim,nla_euler]",
            "steps=2",
            "pairs.n_per_skel=1",
            f"pairs.limit={EVAL_PAIRS}",
            "probes=false",
            "groundtruth=false",
            f"threads={threads}",
            f"out_dir={root / f'eval_{n_clips}'}",
        ],
        root,
    )
    return {
        "clips": sum(r.clips for r in summary.results),
        "characters": len([r for r in summary.results if r.status == "done"]),
        "frames": summary.frames,
        "preprocess_s": prep_s,
        "cache_mb": _du(cache),
        "datamodule_setup_s": setup_s,
        "epoch_steps": steps,
        "train_epoch_s": train_s,
        "train_peak_rss_mb": train_mb,
        "evaluate_s": eval_s,
        "evaluate_peak_rss_mb": eval_mb,
    }


@register("scale")
def bench_scale(repeats: int) -> list[Result]:
    sizes = [
        int(s) for s in os.environ.get("NMB_BENCH_SCALE", ",".join(map(str, SIZES))).split(",")
    ]
    rows: list[Result] = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            m = measure(Path(tmp), n)
            tag = f"{n}_clips"
            note = (
                f"{m['characters']} characters, {m['clips']} cached clips, {m['frames']} frames, "
                f"{m['epoch_steps']} steps an epoch"
            )
            for key, unit in (
                ("preprocess_s", "s"),
                ("cache_mb", "MB"),
                ("datamodule_setup_s", "s"),
                ("train_epoch_s", "s"),
                ("train_peak_rss_mb", "MB"),
                ("evaluate_s", "s"),
                ("evaluate_peak_rss_mb", "MB"),
            ):
                v = m[key]
                rows.append(Result("scale", f"{tag}/{key}", v, v, v, unit, False, note=note))
                note = ""
    return rows
