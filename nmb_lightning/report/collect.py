"""Read a Hydra multirun directory: every job's overrides, outcome, metrics and artefacts."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from ..utils.runs import logged_metrics

# Overrides that are repetitions of one setting, not settings: averaged over.
REPLICATE_KEYS = ("seed", "ckpt_path")
# Set by the Optuna sweeper for each job: never a grouping key.
INTERNAL_KEYS = ("optuna_trial",)


class ReportError(ValueError):
    """The folder is not a sweep we can report on."""


@dataclass
class Job:
    num: int
    dir: Path
    params: dict[str, str]  # override key (without +/++) -> value text
    status: str  # done | failed | pruned | missing
    flat: dict[str, Any] = field(default_factory=dict)  # done.json: the job's flat metrics
    record: dict | None = None  # metrics.json: the evaluation record
    error: str | None = None
    config: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)  # job.json: started, seconds, git, host
    _curves: dict | None = field(default=None, repr=False)

    @property
    def checkpoint(self) -> Path | None:
        own = self.dir / "checkpoints" / "last.ckpt"
        if own.exists():
            return own
        ckpt = self.config.get("ckpt_path")
        return Path(ckpt) if ckpt and Path(ckpt).exists() else None

    def curve(self, key: str = "val/loss") -> list[tuple[int, float]]:
        """(step, value) of a logged metric from the CSV logger."""
        return self._logged().get(key, [])

    def _logged(self) -> dict[str, list[tuple[int, float]]]:
        if self._curves is None:  # read once: every plot asks for several keys
            self._curves = logged_metrics(self.dir)
        return self._curves


@dataclass
class Sweep:
    dir: Path
    task: str  # train | evaluate
    jobs: list[Job]
    multirun: dict  # multirun.yaml (the sweep's own config)
    optuna: dict | None = None  # optimization_results.yaml of an Optuna study

    def varying(self) -> list[str]:
        """Override keys whose value differs between jobs, in override order."""
        keys: list[str] = []
        for j in self.jobs:
            keys += [k for k in j.params if k not in keys]
        return [
            k
            for k in keys
            if k not in INTERNAL_KEYS and len({j.params.get(k) for j in self.jobs}) > 1
        ]


def _key(override: str) -> tuple[str, str]:
    key, _, value = override.partition("=")
    return key.lstrip("+~"), value


def _read_yaml(path: Path) -> dict:
    return OmegaConf.to_container(OmegaConf.load(path), resolve=False) if path.exists() else {}


def load_job(path: Path) -> Job:
    overrides = _read_yaml(path / ".hydra" / "overrides.yaml") or []
    params = dict(_key(o) for o in overrides)
    # the job's resolved config: train writes config.yaml, evaluate records it in metrics.json
    config = _read_yaml(path / "config.yaml")
    job = Job(num=int(path.name), dir=path, params=params, status="missing", config=config)
    if (path / "done.json").exists():
        job.flat = json.loads((path / "done.json").read_text())
        job.status = "pruned" if job.flat.get("pruned") else "done"
    elif (path / "failed.json").exists():
        job.status = "failed"
        job.error = json.loads((path / "failed.json").read_text()).get("error")
    if (path / "metrics.json").exists() and job.status == "done":
        job.record = json.loads((path / "metrics.json").read_text())
    if (path / "job.json").exists():
        job.info = json.loads((path / "job.json").read_text())
    if not job.config:
        job.config = (job.record or {}).get("config") or _read_yaml(path / ".hydra" / "config.yaml")
    return job


def load_sweep(sweep_dir: str | Path) -> Sweep:
    root = Path(sweep_dir)
    if not root.is_dir():
        raise ReportError(f"{root}: no such directory")
    job_dirs = sorted(
        (p for p in root.iterdir() if p.is_dir() and p.name.isdigit()), key=lambda p: int(p.name)
    )
    if not job_dirs:
        raise ReportError(f"{root}: no job folders (0/, 1/, ...): is this a multirun directory?")
    jobs = [load_job(p) for p in job_dirs if (p / ".hydra" / "overrides.yaml").exists()]
    if not jobs:
        raise ReportError(f"{root}: job folders have no .hydra/overrides.yaml")
    multirun = _read_yaml(root / "multirun.yaml")
    task = str((multirun.get("hydra") or {}).get("job", {}).get("name") or "train")
    optuna = _read_yaml(root / "optimization_results.yaml") or None
    return Sweep(dir=root, task=task, jobs=jobs, multirun=multirun, optuna=optuna)
