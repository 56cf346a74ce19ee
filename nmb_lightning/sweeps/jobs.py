"""One Hydra multirun job: record its outcome so a sweep survives failures and can be resumed.

Each job directory gets ``done.json`` (the job's metrics) or ``failed.json`` (one-line error). A
re-run of the same sweep (same ``hydra.sweep.dir``) returns the recorded metrics of finished jobs
without running them again, and retries the failed and missing ones.
"""

from __future__ import annotations

import json
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

from ..cli import run_user_task
from ..utils.fs import atomic_write_text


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
            _write_job_record(job_dir, started, "failed", code)
            atomic_write_text(job_dir / "failed.json", json.dumps({"error": msg}) + "\n")
        print(f"error: job {job_dir.name} failed: {msg}", file=sys.stderr)
        return None
    if is_writer():
        (job_dir / "failed.json").unlink(missing_ok=True)
        _write_job_record(job_dir, started, "done", code)
        atomic_write_text(done, json.dumps(result, indent=1) + "\n")
    return result


def code_version() -> str:
    """The git commit of the running code (``+dirty`` with local changes), or "unknown"."""
    repo = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(
            ["git", "-C", str(repo), "rev-parse", "HEAD"],
            check=True,
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
        dirty = subprocess.run(
            [
                "git",
                "-C",
                str(repo),
                "status",
                "--porcelain",
                "--",
                "nmb_lightning",
                "conf",
                "sweeps",
            ],
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")


def provenance(prog: str, argv: list[str] | None = None) -> dict[str, str]:
    """``git`` (the running code's commit) and ``command`` (as typed) for a run's record."""
    return {
        "git": code_version(),
        "command": " ".join([f"python -m {prog}", *(sys.argv[1:] if argv is None else argv)]),
    }


def _write_job_record(job_dir: Path, started: float, state: str, code: str) -> None:
    """``job.json``: when and where the job ran and on which code (read by the reports)."""
    record = {
        "state": state,
        "started": started,
        "seconds": time.time() - started,
        "git": code,
        "host": platform.node(),
    }
    atomic_write_text(job_dir / "job.json", json.dumps(record, indent=1) + "\n")
