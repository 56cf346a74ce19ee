"""A tiny checkpoint trained on a short zoo, shared by the blending tests."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from ..conftest import REPO


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> dict:
    """Train d=32, 1 layer, 20 steps on the zoo (zero name embeddings): about 30 s."""
    root = tmp_path_factory.mktemp("blend_run")
    run = root / "run"
    env = {**os.environ, "WANDB_MODE": "offline", "WANDB_SILENT": "true"}
    cmd = [sys.executable, "-m", "nmb_lightning.train", f"hydra.run.dir={run}",
           f"data.data_dir={root / 'data'}", "data.embedder=zeros", "data.batch_size=4",
           "model.net.d=32", "model.net.layers=1", "model.net.ffn=64", "trainer.max_steps=20",
           "trainer.val_check_interval=20", "trainer.limit_val_batches=1",
           "callbacks.model_checkpoint.every_n_train_steps=20", "validate_first=false",
           "logger=none"]
    res = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-3000:]
    ckpt = run / "checkpoints" / "last.ckpt"
    assert ckpt.exists()
    return {"ckpt": ckpt, "data_dir": root / "data", "zoo": root / "data" / "zoo" / "seed_0",
            "root": root}


@pytest.fixture(scope="session")
def tiny_model(tiny_run):
    from nmb_lightning.blending import load_checkpoint

    return load_checkpoint(tiny_run["ckpt"])


def cli(*args: str, cwd: Path = REPO) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "nmb_lightning.blend", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600)
