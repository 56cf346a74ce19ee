"""Adds the named sweeps (the repository's ``sweeps/``, shipped in the package as
``nmb_lightning/sweep_configs``) to Hydra's config search path, so ``sweep=<name>`` and
``hparams_search=<name>`` compose like any config group."""

from __future__ import annotations

from importlib.util import find_spec
from pathlib import Path

from hydra.core.config_search_path import ConfigSearchPath
from hydra.plugins.search_path_plugin import SearchPathPlugin

_SPEC = find_spec("nmb_lightning")  # found, not imported: the plugin scan stays cheap
SWEEPS_DIR = (
    Path(_SPEC.origin).resolve().parent / "sweep_configs"
    if _SPEC and _SPEC.origin
    else Path("/nonexistent")
)


class NMBSweepsSearchPath(SearchPathPlugin):
    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        if SWEEPS_DIR.is_dir():
            search_path.append(provider="nmb-sweeps", path=f"file://{SWEEPS_DIR}")
