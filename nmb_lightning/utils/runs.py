"""What a run leaves for its records: the code it ran on, the command typed, its CSV log.

Every committed figure names its commit and command (``provenance``); reports, curves and
diagnostics read a training run's logged metrics through one reader (``logged_metrics``).
"""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path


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


def logged_metrics(run_dir: Path) -> dict[str, list[tuple[int, float]]]:
    """metric -> (step, value) of a run's CSV log (``csv/metrics.csv``; empty without one)."""
    curves: dict[str, list[tuple[int, float]]] = {}
    path = Path(run_dir) / "csv" / "metrics.csv"
    if path.exists():
        with path.open(newline="") as f:
            for row in csv.DictReader(f):
                for k, v in row.items():
                    if k not in ("step", "epoch") and v not in (None, ""):
                        curves.setdefault(k, []).append((int(row["step"]), float(v)))
    return curves
