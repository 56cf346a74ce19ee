"""Parallel sweep jobs on one fresh data folder: preparation is serialised by a file lock."""

from __future__ import annotations

import multiprocessing as mp
import time
from pathlib import Path

from nmb_lightning.utils.fs import file_lock


def _hold(lock: str, log: str, tag: str) -> None:
    with file_lock(lock):
        with open(log, "a") as f:
            f.write(f"start {tag}\n")
            f.flush()
            time.sleep(0.3)
            f.write(f"end {tag}\n")


def test_file_lock_serialises_processes(tmp_path: Path):
    lock, log = str(tmp_path / "d" / ".prepare.lock"), str(tmp_path / "log")
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_hold, args=(lock, log, t)) for t in "ab"]
    for p in procs:
        p.start()
    for p in procs:
        p.join(30)
        assert p.exitcode == 0
    lines = Path(log).read_text().split()
    events = list(zip(lines[::2], lines[1::2], strict=True))
    # each holder's start is followed by its own end: no interleaving
    assert [e[0] for e in events] == ["start", "end", "start", "end"]
    assert events[0][1] == events[1][1] and events[2][1] == events[3][1]
