"""tests/cli.py: a forked command line behaves as the same command in a fresh interpreter."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from . import cli
from .conftest import REPO


def _both(tmp_path, *args: str) -> tuple[subprocess.CompletedProcess, ...]:
    cmd = [sys.executable, "-m", "tests.probe_cmd", *args]
    env = {**os.environ, "NMB_PROBE": "seen"}
    kw = dict(cwd=tmp_path, env={**env, "PYTHONPATH": str(REPO)}, capture_output=True, text=True)
    return cli.run(cmd, timeout=60, **kw), subprocess.run(cmd, timeout=60, **kw)


@pytest.mark.parametrize(
    "args, code",
    [(("exit", "0"), 0), (("exit", "3"), 3), (("kill",), -9), (("raise",), 1), (("atexit",), 0)],
)
def test_a_forked_command_sees_and_ends_as_a_real_one(tmp_path, args, code):
    forked, real = _both(tmp_path, *args)
    assert forked.returncode == real.returncode == code
    assert forked.stdout == real.stdout
    seen = json.loads(forked.stdout.splitlines()[0])
    assert seen == {
        "argv": list(args),
        "cwd": str(tmp_path),
        "probe": "seen",
        "start_method": json.loads(real.stdout.splitlines()[0])["start_method"],
    }
    assert forked.stderr.splitlines()[0] == real.stderr.splitlines()[0] == "to stderr"
    assert forked.stderr.splitlines()[-1] == real.stderr.splitlines()[-1]
    assert ("at exit" in forked.stdout) == (args[0] == "atexit")


def test_a_forked_command_is_forked_and_its_pipe_reads_as_it_writes(tmp_path, monkeypatch):
    monkeypatch.setenv("NMB_TEST_FORK", "1")  # this test is about the forked path
    assert cli.forkable([sys.executable, "-m", "nmb_lightning.train"])
    assert not cli.forkable([sys.executable, "-m", "pip"])
    other_allocator = {**os.environ, "NMB_ALLOCATOR": "system"}
    assert not cli.forkable([sys.executable, "-m", "nmb_lightning.train"], other_allocator)
    proc = cli.Popen(
        [sys.executable, "-m", "tests.probe_cmd", "slow"],
        cwd=REPO,
        stdout=cli.PIPE,
        stderr=cli.PIPE,
        text=True,
    )
    assert isinstance(proc, cli.Popen) and proc.pid != os.getpid()
    first = next(iter(proc.stdout))
    assert json.loads(first)["argv"] == ["slow"]
    assert proc.poll() is None  # read before the command went on
    out, err = proc.communicate(timeout=60)
    assert out == "later\n" and err == "to stderr\n" and proc.returncode == 0
