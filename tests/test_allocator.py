"""The CLIs' allocator choice (NMB_ALLOCATOR): what is chosen, and a real re-execution."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from nmb_lightning.utils import allocator

from .conftest import REPO


def test_choice_of_allocator(tmp_path):
    assert allocator.choose("system") == (None, None)
    lib, warning = allocator.choose("no-such-thing")
    assert lib is None and "NMB_ALLOCATOR=no-such-thing" in warning
    fake = tmp_path / "libfake.so"
    fake.write_bytes(b"")
    assert allocator.choose(str(fake)) == (str(fake), None)
    auto, warning = allocator.choose("auto")
    assert warning is None  # auto never warns: absent means the system allocator
    assert auto in (allocator.find_library("jemalloc"), allocator.find_library("tcmalloc"))
    env = allocator.preload_env("/x/libjemalloc.so.2", {"LD_PRELOAD": "/y/other.so"})
    assert env["LD_PRELOAD"] == "/x/libjemalloc.so.2:/y/other.so"
    assert "retain:true" in env["MALLOC_CONF"]


def _run(setting: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if not k.startswith("_NMB_ALLOCATOR")}
    env["NMB_ALLOCATOR"] = setting
    return subprocess.run(
        [sys.executable, "-m", "nmb_lightning.bench", "--list"],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.skipif(
    not sys.platform.startswith("linux") or allocator.find_library("jemalloc") is None,
    reason="libjemalloc is not installed (apt install libjemalloc2)",
)
def test_a_cli_reexecutes_itself_under_jemalloc():
    res = _run("auto")
    assert res.returncode == 0, res.stderr
    assert "allocator: jemalloc" in res.stdout
    res = _run("system")
    assert res.returncode == 0 and "allocator: system" in res.stdout


def test_an_allocator_that_is_not_there_warns_and_runs():
    res = _run("tcmalloc" if allocator.find_library("tcmalloc") is None else "bogus")
    assert res.returncode == 0, res.stderr
    assert "warning: NMB_ALLOCATOR=" in res.stderr and "allocator:" in res.stdout
