"""A disk that fills (issue 30): every command stops with one line naming the file it could not
write, exit 2, what it wrote before stays valid, and the same command run again after freeing
space completes the work. The full disk is a file-size limit (RLIMIT_FSIZE, SIGXFSZ ignored):
writes past it fail with EFBIG as they fail with ENOSPC on a full device, and no root is needed.
"""

from __future__ import annotations

import functools
import json
import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from nmb_lightning.data.cache import open_cache
from nmb_lightning.utils.fs import DiskFullError, atomic_write_text

from . import cli
from .conftest import REPO

pytestmark = pytest.mark.skipif(not hasattr(resource, "RLIMIT_FSIZE"), reason="needs POSIX")


def _cap(limit: int) -> None:
    """In the command's process: writes past ``limit`` bytes fail with EFBIG."""
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))


def _run(args: list[str], limit: int | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "WANDB_MODE": "offline", "OMP_NUM_THREADS": "1"}
    return cli.run(
        [sys.executable, "-m", *args],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        preexec_fn=functools.partial(_cap, limit) if limit else None,
        fork=limit is None,  # a forked command's output goes to files, which the limit caps
    )


def _one_disk_full_line(res: subprocess.CompletedProcess, under: Path, alone=True) -> str:
    """The error line; ``alone``: the only line (training also logs Lightning's INFO lines)."""
    assert res.returncode == 2, res.stderr[-2000:]
    assert "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 or not alone, lines
    assert [x for x in lines if x.startswith("error:")] == lines[-1:], lines
    assert lines[-1].startswith(f"error: {under}") and "the disk is full" in lines[-1], lines
    return lines[-1]


def test_atomic_writes_name_the_file_a_full_disk_refused(tmp_path, monkeypatch):
    target = tmp_path / "out" / "record.json"
    atomic_write_text(target, "old\n")

    def full(self, *a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Path, "write_text", full)
    with pytest.raises(DiskFullError) as err:
        atomic_write_text(target, "new\n")
    assert err.value.filename == str(target) and "the disk is full" in str(err.value)
    monkeypatch.undo()
    assert target.read_text() == "old\n"  # the previous file, whole
    assert [p.name for p in target.parent.iterdir()] == ["record.json"]  # no temp left


def test_preprocessing_on_a_full_disk_stops_in_one_line_and_the_rerun_completes(
    tmp_path, zoo_cache
):
    raw = Path(json.loads((zoo_cache / "manifest.json").read_text())["raw_dir"])
    out = tmp_path / "cache"
    args = ["nmb_lightning.preprocess", f"raw_dir={raw}", f"out_dir={out}", "embedder=zeros"]
    _one_disk_full_line(_run(args, limit=200_000), out)
    assert not (out / "manifest.json").exists()  # a partial cache is never taken as done
    again = _run(args)
    assert again.returncode == 0, again.stderr[-2000:]
    done, full = open_cache(out), open_cache(zoo_cache)
    assert sorted(done.characters) == sorted(full.characters)
    for name, clips in full.clips.items():
        assert [c.stem for c in done.clips[name]] == [c.stem for c in clips]


def test_training_on_a_full_disk_keeps_its_last_checkpoint_and_resumes(tmp_path, zoo_cache):
    run = tmp_path / "run"
    common = [
        "nmb_lightning.train",
        f"hydra.run.dir={run}",
        "data=cache",
        f"data.cache_dir={zoo_cache}",
        "data.embedder=zeros",
        "data.batch_size=4",
        "model.net.d=32",
        "model.net.layers=1",
        "model.net.ffn=64",
        "logger=none",
        "validate_first=false",
        "trainer.val_check_interval=1000",
        "callbacks.model_checkpoint.every_n_train_steps=2",
        "callbacks.blend_preview=null",
    ]
    ok = _run([*common, "trainer.max_steps=2"])
    assert ok.returncode == 0, ok.stderr[-2000:]
    last = run / "checkpoints" / "last.ckpt"
    size = last.stat().st_size
    # room for small files, not for another checkpoint
    full = _run([*common, "trainer.max_steps=4", f"ckpt_path={last}"], size // 2)
    _one_disk_full_line(full, run, alone=False)
    assert torch.load(last, weights_only=True)["global_step"] == 2  # whole, not truncated
    again = _run([*common, "trainer.max_steps=4", f"ckpt_path={last}"])
    assert again.returncode == 0, again.stderr[-2000:]
    assert torch.load(last, weights_only=True)["global_step"] == 4
