"""A report's inputs, kept beside it: each job's records (no checkpoints) and the facts of the
original sweep that the files themselves do not keep (its folder, time span, machine, code).

``python -m nmb_lightning.report reports/<name>/runs --name <name>`` then rebuilds the same
tables from the repository alone; ``tests/sweeps/test_committed_reports.py`` checks it.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from .collect import Sweep

SOURCE = "source.json"
JOB_FILES = (
    ".hydra/overrides.yaml",
    ".hydra/config.yaml",
    "config.yaml",
    "done.json",
    "failed.json",
    "metrics.json",
    "metrics.md",
    "job.json",
    "csv/metrics.csv",
    "latent_tsne.png",
    "blend_strip.npz",
    "pairs/in_skel/ref.txt",
    "pairs/in_skel/tgt.txt",
    "pairs/x_skel/ref.txt",
    "pairs/x_skel/tgt.txt",
)
SWEEP_FILES = ("multirun.yaml", "optimization_results.yaml")
STUDY_DB = "study.db"


def read_source(folder: Path) -> dict:
    """The recorded facts of an archived sweep ({} for a live sweep folder)."""
    path = Path(folder) / SOURCE
    return json.loads(path.read_text()) if path.exists() else {}


def study_storage(sweep: Sweep) -> str | None:
    """An Optuna study's SQLite storage: the archived copy when reading an archive."""
    if (sweep.dir / STUDY_DB).exists() and read_source(sweep.dir):
        return f"sqlite:///{(sweep.dir / STUDY_DB).resolve()}"
    return (sweep.optuna or {}).get("storage")


def archive(sweep: Sweep, dest: Path, source: dict) -> Path:
    """Copy the sweep's records to ``dest`` (replaced whole, never half-written)."""
    from ..utils.fs import atomic_dir

    with atomic_dir(dest) as tmp:
        for name in SWEEP_FILES:
            if (sweep.dir / name).exists():
                shutil.copyfile(sweep.dir / name, tmp / name)
        storage = (sweep.optuna or {}).get("storage") or ""
        if storage.startswith("sqlite:///") and Path(storage[len("sqlite:///") :]).exists():
            shutil.copyfile(storage[len("sqlite:///") :], tmp / STUDY_DB)
        for job in sweep.jobs:
            for rel in JOB_FILES:
                src = job.dir / rel
                if src.exists():
                    (tmp / job.dir.name / rel).parent.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(src, tmp / job.dir.name / rel)
        (tmp / SOURCE).write_text(json.dumps(source, indent=1) + "\n")
    return Path(dest)
