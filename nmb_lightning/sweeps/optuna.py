"""Optuna studies as a Hydra sweeper, on optuna's ask/tell API (the published
hydra-optuna-sweeper needs optuna < 3).

The sweeper asks the study for ``n_jobs`` trials at a time, turns each into a list of overrides,
hands them to whatever Hydra launcher is configured (basic, joblib, submitit_slurm) and tells the
study each job's objective. Every trial is a normal multirun job directory. Jobs report their
validation metric to the same RDB storage as they train (``PruningCallback``), so the study's
pruner can stop bad trials early; a pruned job returns ``{"pruned": true}`` and the sweeper
tells the study so. The same storage and study name continue a study: finished trials count
towards ``n_trials``, trials left running by a killed sweep are marked failed and redone.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import lightning as L
from omegaconf import DictConfig, OmegaConf

TRIAL_KEY = "optuna_trial"  # the override that tells a job which trial it is (storage id)


class SweepConfigError(ValueError):
    """A search space or study option that cannot work."""


class StudyFailing(RuntimeError):
    """Trial after trial fails: the study stops instead of asking new ones forever."""


def _distribution(name: str, value: Any):
    """An optuna distribution from a Hydra sweep override (``choice``, ``range``, ``interval``,
    ``tag(log, interval(...))``, ``tag(int, interval(...))``) or a plain list of choices."""
    import optuna.distributions as D
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.core.override_parser.types import ChoiceSweep, IntervalSweep, RangeSweep

    if isinstance(value, (list, tuple)) or OmegaConf.is_list(value):
        return D.CategoricalDistribution(list(value))
    try:
        override = OverridesParser.create().parse_override(f"{name}={value}")
    except Exception as exc:  # hydra's grammar errors name the problem
        raise SweepConfigError(f"search space {name}: cannot parse {value!r}: {exc}") from None
    v = override.value()
    if isinstance(v, ChoiceSweep):
        return D.CategoricalDistribution([x for x in v.list])
    if isinstance(v, RangeSweep):
        values = list(override.sweep_iterator())
        return D.CategoricalDistribution(values)
    if isinstance(v, IntervalSweep):
        log = "log" in v.tags
        if "int" in v.tags or (isinstance(v.start, int) and isinstance(v.end, int) and not log):
            return D.IntDistribution(int(v.start), int(v.end), log=log)
        return D.FloatDistribution(float(v.start), float(v.end), log=log)
    raise SweepConfigError(
        f"search space {name}: {value!r} is not a sweep (use choice(...), "
        "range(...), interval(...) or tag(log, interval(...)))"
    )


def _flatten(params: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in params.items():
        if isinstance(v, Mapping):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def search_space(params: Mapping[str, Any] | None) -> dict:
    """Name -> optuna distribution for every declared parameter (``a.b: x`` or nested)."""
    return {k: _distribution(k, v) for k, v in _flatten(params or {}).items()}


def split_arguments(arguments: Sequence[str]) -> tuple[list[str], dict]:
    """Command-line overrides: (fixed ones passed to every job, sweep ones added to the space)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    fixed, space = [], {}
    for override in OverridesParser.create().parse_overrides(list(arguments)):
        if override.is_sweep_override():
            key = override.get_key_element()
            space[key] = _distribution(key, override.input_line.partition("=")[2])
        else:
            fixed.append(override.input_line)
    return fixed, space


def _format(value: Any) -> str:
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str) and any(c in value for c in " ,()[]{}=:'\""):
        return "'" + value.replace("'", "\\'") + "'"
    return str(value)


def _instantiate(cfg: Any):
    from hydra.utils import instantiate

    if cfg is None or (isinstance(cfg, Mapping) and not cfg):
        return None
    return instantiate(cfg) if isinstance(cfg, (dict, DictConfig)) else cfg


class StudyDriver:
    """The sweep loop, independent of Hydra's plugin classes (which only delegate here)."""

    def __init__(
        self,
        study_name: str,
        storage: str | None,
        direction: str,
        objective: str,
        n_trials: int,
        n_jobs: int,
        sampler: Any,
        pruner: Any,
        params: Any,
        enqueue: Sequence[Mapping] | None,
        prune_on: str,
        max_failures: int = 4,
    ) -> None:
        if direction not in ("minimize", "maximize"):
            raise SweepConfigError(f"direction {direction!r}: choose minimize or maximize")
        if n_trials < 1 or n_jobs < 1:
            raise SweepConfigError(f"n_trials ({n_trials}) and n_jobs ({n_jobs}) must be >= 1")
        self.study_name, self.storage = study_name, storage
        self.direction, self.objective, self.prune_on = direction, objective, prune_on
        self.n_trials, self.n_jobs = int(n_trials), int(n_jobs)
        self.sampler_cfg, self.pruner_cfg = sampler, pruner
        self.params = params
        self.enqueue = [dict(e) for e in (enqueue or [])]
        self.max_failures = int(max_failures)  # consecutive failed trials that stop the study

    def open_study(self):
        import optuna

        if self.storage and self.storage.startswith("sqlite:///"):
            Path(self.storage[len("sqlite:///") :]).parent.mkdir(parents=True, exist_ok=True)
        study = optuna.create_study(
            study_name=self.study_name,
            storage=self.storage,
            sampler=_instantiate(self.sampler_cfg),
            pruner=_instantiate(self.pruner_cfg),
            direction=self.direction,
            load_if_exists=True,
        )
        n = len(study.trials)
        seed = (
            (self.sampler_cfg or {}).get("seed")
            if isinstance(self.sampler_cfg, (dict, DictConfig))
            else None
        )
        if n and seed is not None:
            # a resumed study with the same seed would replay the first run's random draws
            from hydra.utils import instantiate

            study.sampler = instantiate(self.sampler_cfg, seed=int(seed) + n)
        return study

    def run(self, arguments: Sequence[str], launch, sweep_dir: Path) -> Any:
        """``launch(list_of_override_lists, first_job_idx)`` -> JobReturns, in order."""
        from hydra.core.utils import JobStatus
        from optuna.trial import TrialState

        fixed, extra = split_arguments(arguments)
        space = {
            **search_space(
                OmegaConf.to_container(self.params, resolve=True)
                if OmegaConf.is_config(self.params)
                else self.params
            ),
            **extra,
        }
        if not space:
            raise SweepConfigError(
                "the Optuna sweeper has no parameters: set "
                "hydra.sweeper.params (see sweeps/hparams_search/)"
            )
        study = self.open_study()
        for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
            study.tell(t.number, state=TrialState.FAIL)  # left running by a killed sweep
        queued = {
            json.dumps(
                t.params or t.system_attrs.get("fixed_params", {}), sort_keys=True, default=str
            )
            for t in study.get_trials(deepcopy=False)
        }
        for params in self.enqueue:
            if json.dumps(params, sort_keys=True, default=str) not in queued:
                study.enqueue_trial(params)
        counted = (TrialState.COMPLETE, TrialState.PRUNED)
        # continue the job numbering of a resumed study's folder
        job_idx = 1 + max(
            (int(p.name) for p in Path(sweep_dir).iterdir() if p.name.isdigit()), default=-1
        )
        in_a_row = 0
        while True:
            write_results(study, Path(sweep_dir), self)  # progress on disk after every batch
            finished = len(study.get_trials(deepcopy=False, states=counted))
            todo = self.n_trials - finished
            if todo <= 0:
                break
            trials = [study.ask(space) for _ in range(min(self.n_jobs, todo))]
            overrides = [
                fixed
                + [f"{k}={_format(v)}" for k, v in t.params.items()]
                + [f"+{TRIAL_KEY}={t._trial_id}"]
                for t in trials
            ]
            returns = launch(overrides, job_idx)
            job_idx += len(trials)
            for trial, ret in zip(trials, returns, strict=True):
                value = ret.return_value if ret.status == JobStatus.COMPLETED else None
                trial.set_user_attr("job_dir", _job_dir(ret))
                failed = False
                if not isinstance(value, Mapping):
                    study.tell(trial, state=TrialState.FAIL)
                    failed = True
                elif value.get("pruned"):
                    study.tell(trial, state=TrialState.PRUNED)
                elif self.objective not in value or not math.isfinite(value[self.objective]):
                    study.tell(trial, state=TrialState.FAIL)
                    failed = True
                    print(
                        f"[optuna] trial {trial.number}: no finite {self.objective!r} in "
                        f"the job's metrics ({', '.join(sorted(value)) or 'none'})"
                    )
                else:
                    study.tell(trial, float(value[self.objective]))
                in_a_row = in_a_row + 1 if failed else 0
            if self.max_failures and in_a_row >= self.max_failures:
                write_results(study, Path(sweep_dir), self)
                raise StudyFailing(
                    f"{sweep_dir}: {in_a_row} trials in a row failed (last: job "
                    f"{_job_dir(returns[-1]) or '?'}); fix the cause, then run the same command "
                    "to continue the study (hydra.sweeper.max_failures=0: never stop)"
                )
        return study


def _job_dir(ret) -> str:
    try:
        return str(ret.hydra_cfg.hydra.runtime.output_dir)
    except AttributeError:
        return ""


def write_results(study, sweep_dir: Path, driver: StudyDriver) -> None:
    """``optimization_results.yaml`` (best trial) and ``history.csv`` (every trial)."""
    from optuna.trial import TrialState

    from ..utils.fs import atomic_write_text

    sweep_dir.mkdir(parents=True, exist_ok=True)
    done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    summary: dict[str, Any] = {
        "study_name": study.study_name,
        "storage": driver.storage,
        "direction": driver.direction,
        "objective": driver.objective,
        "n_trials": len(study.trials),
        "states": {
            s.name.lower(): len(study.get_trials(deepcopy=False, states=(s,))) for s in TrialState
        },
    }
    if done:
        best = study.best_trial
        summary.update(
            best_value=best.value,
            best_params=best.params,
            best_trial=best.number,
            best_job_dir=best.user_attrs.get("job_dir"),
        )
    atomic_write_text(sweep_dir / "optimization_results.yaml", OmegaConf.to_yaml(summary))
    names = sorted({k for t in study.trials for k in t.params})
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["number", "state", "value", *names, "last_step", "seconds", "job_dir"])
    for t in study.trials:
        seconds = (
            (t.datetime_complete - t.datetime_start).total_seconds()
            if t.datetime_complete and t.datetime_start
            else ""
        )
        last = max(t.intermediate_values) if t.intermediate_values else ""
        w.writerow(
            [
                t.number,
                t.state.name.lower(),
                "" if t.value is None else t.value,
                *[t.params.get(k, "") for k in names],
                last,
                seconds,
                t.user_attrs.get("job_dir", ""),
            ]
        )
    atomic_write_text(sweep_dir / "history.csv", buf.getvalue())
    print(f"[optuna] {summary['states']} -> {sweep_dir / 'optimization_results.yaml'}")


class PruningCallback(L.Callback):
    """Reports the monitored validation metric of a trial to its study and stops the run when the
    study's pruner says so (the job then returns ``pruned``)."""

    def __init__(self, study, trial_id: int, monitor: str) -> None:
        import optuna

        self.trial = optuna.trial.Trial(study, trial_id)
        self.monitor = monitor
        self.pruned_at: int | None = None

    def on_validation_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if trainer.sanity_checking or trainer.global_step == 0:
            return
        prune = False
        if trainer.is_global_zero:  # one report per validation; every rank obeys the decision
            value = trainer.callback_metrics.get(self.monitor)
            if value is not None:
                self.trial.report(float(value), step=int(trainer.global_step))
                prune = self.trial.should_prune()
                if prune:
                    print(
                        f"[optuna] trial pruned at step {trainer.global_step} "
                        f"({self.monitor} = {float(value):.4f})"
                    )
        if trainer.strategy.broadcast(prune, src=0):
            self.pruned_at = int(trainer.global_step)
            trainer.should_stop = True


def job_pruning_callback(trial_id: int) -> PruningCallback:
    """The pruning callback of a trial job, from the sweeper settings Hydra gives every job."""
    import optuna
    from hydra.core.hydra_config import HydraConfig

    sweeper = HydraConfig.get().sweeper
    study = optuna.load_study(
        study_name=sweeper.study_name,
        storage=sweeper.storage,
        pruner=_instantiate(sweeper.get("pruner")),
    )
    return PruningCallback(study, int(trial_id), str(sweeper.get("prune_on", "val/loss")))
