"""The main job shows the user's run, not library notes they cannot act on (issue 30)."""

from __future__ import annotations

import subprocess
import sys

from ..conftest import REPO


def test_a_training_run_prints_no_library_tips_or_deprecation_notes(zoo_cache, tmp_path):
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "nmb_lightning.train",
            "data=cache",
            f"data.cache_dir={zoo_cache}",
            "data.embedder=zeros",
            "model.net.d=32",
            "model.net.layers=1",
            "model.net.ffn=64",
            "trainer.max_steps=12",  # more steps than the zoo's batches per epoch
            "trainer.log_every_n_steps=50",
            "logger=csv",
            f"hydra.run.dir={tmp_path / 'run'}",
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    text = res.stdout + res.stderr
    for note in ("litlogger", "smaller than the logging interval", "is deprecated"):
        assert note not in text, note
    assert "run directory:" in res.stdout  # the run's own report is still there
