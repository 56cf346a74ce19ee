"""An AnyTop-processed dataset is a file users download: reading it must never run code
(issue 30), and a malformed one is one line naming the file."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from nmb_lightning.utils.safe_npy import UnsafePickleError, load_npy_plain

from .. import cli

REPO = Path(__file__).resolve().parents[2]


class _RunsACommand:
    """What a crafted cond.npy holds: unpickling it calls os.system."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def _anytop_folder(root: Path, cond) -> Path:
    (root / "motions").mkdir(parents=True)
    np.save(root / "motions" / "Bat_Fly_1.npy", np.zeros((40, 3, 13), np.float32))
    np.save(root / "cond.npy", np.array(cond, dtype=object), allow_pickle=True)
    return root


def _preprocess(src: Path, out: Path) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "nmb_lightning.preprocess", f"raw_dir={src}", f"out_dir={out}"]
    return cli.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=300)


def test_a_crafted_cond_npy_runs_nothing_and_is_refused_in_one_line(tmp_path):
    marker = tmp_path / "pwned"
    src = _anytop_folder(tmp_path / "ds", {"Bat": {"joints_names": _RunsACommand(marker)}})
    # the trap is real: numpy's own loader runs the command
    np.load(src / "cond.npy", allow_pickle=True)
    assert marker.exists()
    marker.unlink()

    res = _preprocess(src, tmp_path / "cache")
    assert res.returncode == 2, res.stderr
    assert not marker.exists()
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr
    assert str(src / "cond.npy") in lines[0] and "posix.system" in lines[0]
    assert not (tmp_path / "cache" / "manifest.json").exists()


def test_a_cond_npy_without_joint_names_is_one_line_naming_it(tmp_path):
    src = _anytop_folder(tmp_path / "ds", {"Bat": {"parents": [-1, 0, 1]}})
    res = _preprocess(src, tmp_path / "cache")
    assert res.returncode == 2
    line = res.stderr.strip()
    assert "\n" not in line and "Traceback" not in line
    assert str(src / "cond.npy") in line and "'Bat' lacks joints_names" in line


def test_plain_data_round_trips_and_any_other_global_is_refused(tmp_path):
    data = {"a": np.arange(3.0), "b": [1, "x", 2.5], "c": np.float32(1), "d": {"e": None}}
    np.save(tmp_path / "ok.npy", np.array(data, dtype=object), allow_pickle=True)
    got = load_npy_plain(tmp_path / "ok.npy").item()
    assert got["b"] == [1, "x", 2.5] and got["d"] == {"e": None} and got["c"] == np.float32(1)
    np.testing.assert_array_equal(got["a"], np.arange(3.0))
    np.save(tmp_path / "num.npy", np.eye(2))
    np.testing.assert_array_equal(load_npy_plain(tmp_path / "num.npy"), np.eye(2))

    np.save(tmp_path / "bad.npy", np.array([Path("x")], dtype=object), allow_pickle=True)
    with pytest.raises(UnsafePickleError, match="pathlib"):
        load_npy_plain(tmp_path / "bad.npy")
    (tmp_path / "cut.npy").write_bytes((tmp_path / "ok.npy").read_bytes()[:-20])
    with pytest.raises(ValueError, match="unreadable pickled array"):
        load_npy_plain(tmp_path / "cut.npy")
