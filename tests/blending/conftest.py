"""Helpers of the blending tests (the tiny checkpoint fixture lives in tests/conftest.py)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from ..cli import run
from ..conftest import REPO


def cli(*args: str, cwd: Path = REPO) -> subprocess.CompletedProcess:
    return run(
        [sys.executable, "-m", "nmb_lightning.blend", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
    )
