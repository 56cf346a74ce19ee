"""Shared plumbing of the command-line entry points: config location and user-error handling."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path

from omegaconf import OmegaConf

# conf/ at the repository's top level is what users edit; the package reaches it through the
# link nmb_lightning/conf, which an installed wheel holds as a real folder.
CONFIG_DIR = str(Path(__file__).resolve().parent / "conf")

# Our Hydra plugins (sweeps search path, Optuna sweeper) are a portion of the hydra_plugins
# namespace, which Hydra scans when an entry point starts. A wheel installs it at the top level;
# a source checkout (editable install) keeps it in _plugins, put on the path here.
_PLUGINS = Path(__file__).resolve().parent / "_plugins"
if _PLUGINS.is_dir() and str(_PLUGINS) not in sys.path:
    sys.path.append(str(_PLUGINS))

if not OmegaConf.has_resolver("basename"):
    OmegaConf.register_new_resolver("basename", lambda p: Path(str(p)).name or "data")


def run_user_task(task: Callable[[], int | None], debug: bool = False) -> int:
    """Run ``task``; a user mistake prints one line and exits 2 (tracebacks with ``debug``
    or ``HYDRA_FULL_ERROR=1``)."""
    from hydra.errors import InstantiationException
    from omegaconf.errors import MissingMandatoryValue

    from .data.cache import CacheError
    from .data.preprocess import PreprocessError
    from .motion import BVHError, FaceJointsError

    user_errors = (
        BVHError,
        FaceJointsError,
        CacheError,
        PreprocessError,
        FileNotFoundError,
        ValueError,
        MissingMandatoryValue,
    )
    try:
        return task() or 0
    except InstantiationException as exc:  # a config value the built object refuses
        cause = exc.__cause__
        if (
            debug
            or os.environ.get("HYDRA_FULL_ERROR") == "1"
            or not isinstance(cause, (ValueError, TypeError))
        ):
            raise
        key = str(exc).rsplit("full_key:", 1)[-1].strip() if "full_key:" in str(exc) else "config"
        print(f"error: {key}: {str(cause).splitlines()[0]}", file=sys.stderr)
        return 2
    except user_errors as exc:
        if debug or os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        msg = (
            f"missing required option {exc.full_key}: pass {exc.full_key}=..."
            if isinstance(exc, MissingMandatoryValue)
            else str(exc)
        )
        print(f"error: {msg}", file=sys.stderr)
        return 2


def set_threads(threads: int | None) -> None:
    """Torch CPU threads of this process; parallel sweep jobs want 1 each, not all cores each."""
    if threads:
        import torch

        torch.set_num_threads(int(threads))
