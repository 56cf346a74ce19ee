"""``hydra/sweeper=optuna``: a Hydra Sweeper over nmb_lightning.sweeps.optuna.StudyDriver.

The class must live in the ``hydra_plugins`` namespace for Hydra to accept it; the logic
lives in nmb_lightning so it is tested and documented with the rest of the code.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

from hydra.core.plugins import Plugins
from hydra.plugins.sweeper import Sweeper
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, OmegaConf


class OptunaSweeper(Sweeper):
    def __init__(
        self,
        study_name: str,
        storage: str | None,
        direction: str = "minimize",
        objective: str = "val/loss",
        n_trials: int = 20,
        n_jobs: int = 1,
        sampler: Any = None,
        pruner: Any = None,
        params: Any = None,
        enqueue: Any = None,
        prune_on: str = "val/loss",
        max_failures: int = 4,
    ) -> None:
        from nmb_lightning.sweeps.optuna import StudyDriver

        self.driver = StudyDriver(
            study_name,
            storage,
            direction,
            objective,
            n_trials,
            n_jobs,
            sampler,
            pruner,
            params,
            enqueue,
            prune_on,
            max_failures,
        )
        self.config: DictConfig | None = None
        self.launcher = None

    def setup(
        self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig
    ) -> None:
        self.config = config
        self.launcher = Plugins.instance().instantiate_launcher(
            hydra_context=hydra_context, task_function=task_function, config=config
        )

    def sweep(self, arguments: list[str]) -> Any:
        assert self.config is not None and self.launcher is not None
        sweep_dir = Path(self.config.hydra.sweep.dir)
        sweep_dir.mkdir(parents=True, exist_ok=True)
        OmegaConf.save(self.config, sweep_dir / "multirun.yaml")  # as Hydra's basic sweeper

        def launch(overrides: list[list[str]], first: int):
            return self.launcher.launch(overrides, initial_job_idx=first)

        from nmb_lightning.sweeps.optuna import SweepConfigError

        try:
            return self.driver.run(arguments, launch, sweep_dir)
        except SweepConfigError as exc:  # a user mistake: one line, exit 2
            if os.environ.get("HYDRA_FULL_ERROR") == "1":
                raise
            print(f"error: {exc}", file=sys.stderr)
            sys.exit(2)
