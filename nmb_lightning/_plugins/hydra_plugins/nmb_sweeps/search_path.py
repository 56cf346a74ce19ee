"""Adds the repository's ``sweeps/`` folder to Hydra's config search path, so the named sweeps
(``sweep=<name>``) and Optuna studies (``hparams_search=<name>``) compose like any config group."""

from __future__ import annotations

from pathlib import Path

from hydra.core.config_search_path import ConfigSearchPath
from hydra.plugins.search_path_plugin import SearchPathPlugin

SWEEPS_DIR = Path(__file__).resolve().parents[4] / "sweeps"


class NMBSweepsSearchPath(SearchPathPlugin):
    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        if SWEEPS_DIR.is_dir():
            search_path.append(provider="nmb-sweeps", path=f"file://{SWEEPS_DIR}")
