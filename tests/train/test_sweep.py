"""Hydra multirun: each job trains and evaluates into its own directory; a failing job is
recorded and does not stop the others; re-running the sweep fills in only what is missing."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from ..conftest import REPO


def test_multirun_with_a_failing_job_and_rerun(tmp_path):
    sweep = tmp_path / "sweep"
    args = [
        sys.executable,
        "-m",
        "nmb_lightning.train",
        "-m",
        f"hydra.sweep.dir={sweep}",
        f"data.data_dir={tmp_path / 'data'}",
        "data.embedder=zeros",
        "data.batch_size=4",
        "model.net.d=32",
        "model.net.layers=1",
        "model.net.ffn=64",
        "trainer.max_steps=4",
        "trainer.val_check_interval=4",
        "trainer.limit_val_batches=1",
        "validate_first=false",
        "logger=none",
        "callbacks.model_checkpoint.every_n_train_steps=4",
        "evaluate={steps:2,settings:[in_skel],methods:[ours_ddim],probes:false,"
        "groundtruth:false,pairs:{n_per_skel:1,limit:1}}",
        "model.net.heads=4,3",
    ]  # 32 channels do not split into 3 heads: job 1 fails
    env = {**os.environ, "WANDB_MODE": "offline"}
    first = subprocess.run(args, cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    assert first.returncode == 0, first.stderr[-3000:]
    assert (sweep / "0" / "done.json").exists() and (sweep / "0" / ".hydra").is_dir()
    metrics = json.loads((sweep / "0" / "metrics.json").read_text())
    assert metrics["results"][0]["method"] == "ours_ddim"
    assert "eval/in_skel/ours_ddim/fid" in json.loads((sweep / "0" / "done.json").read_text())
    failed = json.loads((sweep / "1" / "failed.json").read_text())
    assert failed["error"] and not (sweep / "1" / "done.json").exists()
    again = subprocess.run(args, cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    assert again.returncode == 0
    assert "0: already done" in again.stdout  # job 0 is not trained again
    assert (sweep / "1" / "failed.json").exists()  # job 1 was tried again and failed again
