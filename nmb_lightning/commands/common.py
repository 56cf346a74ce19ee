"""Shared plumbing of the command-line entry points: config location, user-error handling, and
a Hydra job's done/failed record."""

from __future__ import annotations

import contextlib
import json
import logging
import os
import platform
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from omegaconf import OmegaConf

from ..utils.config import CONFIG_DIR
from ..utils.fs import DiskFullError, atomic_write_text, file_lock, no_space
from ..utils.runs import code_version

# Our Hydra plugins (sweeps search path, Optuna sweeper) are a portion of the hydra_plugins
# namespace, which Hydra scans when an entry point starts. A wheel installs it at the top level;
# a source checkout (editable install) keeps it in _plugins, put on the path here.
_PLUGINS = Path(__file__).resolve().parents[1] / "_plugins"
if _PLUGINS.is_dir() and str(_PLUGINS) not in sys.path:
    sys.path.append(str(_PLUGINS))

if not OmegaConf.has_resolver("basename"):
    OmegaConf.register_new_resolver("basename", lambda p: Path(str(p)).name or "data")


def run_user_task(task: Callable[[], int | None], debug: bool = False) -> int:
    """Run ``task``; a user mistake prints one line and exits 2 (tracebacks with ``debug``
    or ``HYDRA_FULL_ERROR=1``)."""
    from hydra.errors import InstantiationException
    from omegaconf.errors import MissingMandatoryValue

    from ..data.cache import CacheError
    from ..data.preprocess import PreprocessError
    from ..motion import BVHError, FaceJointsError

    user_errors = (
        DiskFullError,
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
    except OSError as exc:  # a full disk met outside our atomic writes (a library's own file)
        if not no_space(exc) or debug or os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        print(f"error: {DiskFullError(exc.errno, exc.strerror, exc.filename)}", file=sys.stderr)
        return 2


class _DropLibraryTips(logging.Filter):
    """Lightning's advertisement for its cloud logger: nothing a user of ours acts on."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "litlogger" not in record.getMessage()


def quiet_library_notes() -> None:
    """Silence the library messages a user sees on the main job that are not theirs to act
    on (issue 30): Lightning's litlogger tip, and its warning that an epoch (the zoo's 9
    batches) is shorter than the logging interval, which counts global steps anyway, and
    Lightning's deprecation note about its own use of torch's pytree API."""
    import warnings

    for name in ("lightning.pytorch.utilities.rank_zero", "lightning.fabric.utilities.rank_zero"):
        logging.getLogger(name).addFilter(_DropLibraryTips())
    warnings.filterwarnings("ignore", message=r".*smaller than the logging interval.*")
    # Lightning's own use of a torch API that torch 2.13 deprecates (fixed upstream, not here)
    warnings.filterwarnings("ignore", message=r".*treespec, LeafSpec\)` is deprecated.*")


def set_threads(threads: int | None) -> None:
    """Torch CPU threads of this process; parallel sweep jobs want 1 each, not all cores each."""
    if threads:
        import torch

        torch.set_num_threads(int(threads))


def job_state() -> tuple[bool, Path]:
    """(inside a multirun, this job's output directory)."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    hc = HydraConfig.get()
    return hc.mode == RunMode.MULTIRUN, Path(hc.runtime.output_dir)


def run_cli_job(
    task: Callable[[], dict],
    debug: bool = False,
    rerun_done: bool = False,
    is_writer: Callable[[], bool] = lambda: True,
) -> dict | None:
    """Run ``task`` (returning flat metrics) as a single run or as one multirun job.

    A single run exits with run_user_task's code on user errors. Inside a multirun any failure
    is recorded in ``failed.json`` and the sweep goes on; the return value (metrics, or None for
    a failed job) is what sweepers such as Optuna read. ``is_writer`` is false on DDP ranks > 0.
    """
    multirun, job_dir = job_state()
    result: dict = {}

    def body() -> int:
        result.update(task())
        return 0

    if not multirun:
        code = run_user_task(body, debug=debug)
        if code:
            sys.exit(code)
        return result
    with _job_lock(job_dir):  # an earlier sweep's worker may still be running this job
        done = job_dir / "done.json"
        if done.exists() and not rerun_done:
            print(f"{job_dir}: already done (rerun_done=true to run it again)")
            return json.loads(done.read_text())
        started, code = time.time(), code_version()  # the code the job starts on, not ends on
        try:
            run_user_task(body, debug=True)
        except Exception as exc:  # noqa: BLE001 - any failure of this job is its own
            text = str(exc).strip()
            msg = f"{type(exc).__name__}: {text.splitlines()[0] if text else ''}"
            if is_writer():
                write_job_record(job_dir, started, "failed", code)
                atomic_write_text(job_dir / "failed.json", json.dumps({"error": msg}) + "\n")
            print(f"error: job {job_dir.name} failed: {msg}", file=sys.stderr)
            return None
        if is_writer():
            (job_dir / "failed.json").unlink(missing_ok=True)
            write_job_record(job_dir, started, "done", code)
            atomic_write_text(done, json.dumps(result, indent=1) + "\n")
        return result


@contextlib.contextmanager
def _job_lock(job_dir: Path) -> Iterator[None]:
    """Hold ``job_dir/.job.lock`` while the job runs. A driver SIGKILLed alone leaves its
    joblib workers running their jobs; the same command again then waits for each such job
    (and finds it done) instead of training it a second time into the same folder. DDP ranks
    > 0 run inside rank 0's job and take no lock."""
    if int(os.environ.get("LOCAL_RANK", "0")) or int(os.environ.get("RANK", "0")):
        yield
        return
    path = job_dir / ".job.lock"
    with contextlib.ExitStack() as held:
        try:
            held.enter_context(file_lock(path, wait=False))
        except BlockingIOError:
            print(f"{job_dir}: another process is still running this job; waiting", flush=True)
            held.enter_context(file_lock(path))
        yield


def write_job_record(job_dir: Path, started: float, state: str, code: str) -> None:
    """``job.json``: when and where the job ran and on which code (read by the reports)."""
    record = {
        "state": state,
        "started": started,
        "seconds": time.time() - started,
        "git": code,
        "host": platform.node(),
    }
    atomic_write_text(job_dir / "job.json", json.dumps(record, indent=1) + "\n")


__all__ = ["CONFIG_DIR", "job_state", "run_cli_job", "run_user_task", "set_threads"]
