"""The tree passes ruff's checks (the rules in pyproject.toml) and is ruff-formatted, so CI
fails on a lint or format error."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import pytest

from .conftest import REPO


@pytest.mark.parametrize(
    "command",
    [
        ["check", "nmb_lightning", "tests", "sweeps"],
        ["format", "--check", "nmb_lightning", "tests"],
    ],
    ids=["check", "format"],
)
def test_ruff_is_clean(command):
    if importlib.util.find_spec("ruff") is None:
        pytest.skip("ruff is not installed (pip install -e '.[test]')")
    res = subprocess.run(
        [sys.executable, "-m", "ruff", *command],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-1000:]
