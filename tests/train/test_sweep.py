"""Hydra multirun: each job trains and evaluates into its own directory; a failing job is
recorded and does not stop the others; re-running the sweep fills in only what is missing."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
import torch

from .. import cli
from ..conftest import REPO


def sweep_command(*overrides: str) -> list[str]:
    """``python -m nmb_lightning.train -m <overrides>``."""
    return [sys.executable, "-m", "nmb_lightning.train", "-m", *overrides]


def tiny_sweep(sweep, data_dir, steps: int) -> list[str]:
    """A multirun of the tiny network on the zoo: ``steps`` steps, validated at the end. The
    data folder is the session's prepared one (``tiny_run``'s), which the jobs only read: each
    test generating a zoo of its own cost ~10 s."""
    return [
        f"hydra.sweep.dir={sweep}",
        f"data.data_dir={data_dir}",
        "data.embedder=zeros",
        "data.batch_size=4",
        "model.net.d=32",
        "model.net.layers=1",
        "model.net.ffn=64",
        "callbacks.blend_preview.steps=2",
        f"trainer.max_steps={steps}",
        f"trainer.val_check_interval={steps}",
        "trainer.limit_val_batches=1",
        "validate_first=false",
        "logger=none",
    ]


def test_multirun_with_a_failing_job_and_rerun(tiny_run, tmp_path):
    sweep = tmp_path / "sweep"
    args = sweep_command(
        *tiny_sweep(sweep, tiny_run["data_dir"], steps=4),
        "callbacks.model_checkpoint.every_n_train_steps=4",
        "evaluate={steps:2,settings:[in_skel],methods:[ours_ddim],probes:false,"
        "groundtruth:false,pairs:{n_per_skel:1,limit:1}}",
        "model.net.heads=4,3",
    )  # 32 channels do not split into 3 heads: job 1 fails
    env = {**os.environ, "WANDB_MODE": "offline"}
    first = cli.run(args, cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    assert first.returncode == 0, first.stderr[-3000:]
    assert (sweep / "0" / "done.json").exists() and (sweep / "0" / ".hydra").is_dir()
    metrics = json.loads((sweep / "0" / "metrics.json").read_text())
    assert metrics["results"][0]["method"] == "ours_ddim"
    assert "eval/in_skel/ours_ddim/fid" in json.loads((sweep / "0" / "done.json").read_text())
    failed = json.loads((sweep / "1" / "failed.json").read_text())
    assert failed["error"] and not (sweep / "1" / "done.json").exists()
    again = cli.run(args, cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    assert again.returncode == 0
    assert "0: already done" in again.stdout  # job 0 is not trained again
    assert (sweep / "1" / "failed.json").exists()  # job 1 was tried again and failed again


def test_sigkilled_multirun_driver_resumes_its_job_and_finishes_each_once(tiny_run, tmp_path):
    """The basic launcher runs every job in the driver's process: a SIGKILL at job 0's step 3
    kills the whole sweep. The same command again resumes job 0 from its step-2 last.ckpt
    (not from step 0, and not taken as done), runs job 1, and the sweep's report builds."""
    sweep = tmp_path / "sweep"
    args = [
        "nmb_lightning.train",
        "-m",
        *tiny_sweep(sweep, tiny_run["data_dir"], steps=4),
        "callbacks.model_checkpoint.every_n_train_steps=2",
        "seed=1,2",
    ]
    env = {**os.environ, "WANDB_MODE": "offline"}
    run = [sys.executable, "-m"]
    killed = cli.run(
        [*run, "tests.kill", "step", "3", *args],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert killed.returncode == -9, killed.stderr[-2000:]
    job0, job1 = sweep / "0", sweep / "1"
    assert (job0 / "checkpoints" / "last.ckpt").exists() and not (job0 / "done.json").exists()
    assert not (job1 / "done.json").exists()
    again = cli.run([*run, *args], cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    assert again.returncode == 0, again.stderr[-3000:]
    assert f"{job0}: resuming the interrupted job" in again.stdout
    assert f"{job1}: resuming" not in again.stdout
    for job in (job0, job1):
        ckpt = torch.load(job / "checkpoints" / "last.ckpt", weights_only=True)
        assert ckpt["global_step"] == 4
        assert json.loads((job / "job.json").read_text())["state"] == "done"
        assert "val/loss" in json.loads((job / "done.json").read_text())
    third = cli.run([*run, *args], cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    assert third.returncode == 0 and third.stdout.count("already done") == 2
    report = cli.run(
        [
            *run,
            "nmb_lightning.report",
            str(sweep),
            "--out",
            str(tmp_path / "reports"),
            "--no-strip",
        ],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert report.returncode == 0, report.stderr[-2000:]
    table = (tmp_path / "reports" / "sweep.md").read_text()
    losses = [json.loads((j / "done.json").read_text())["val/loss"] for j in (job0, job1)]
    assert f"| all jobs | 2 | {sum(losses) / 2:.4f} |" in table and "jobs: 2 done" in table


@pytest.mark.slow
def test_sigkilled_joblib_sweep_resumes_and_finishes_each_job_once(tiny_run, tmp_path):
    """hydra/launcher=joblib runs the jobs in worker processes: SIGKILL the driver and its
    workers (the whole process group, as a lost terminal or a pre-empted node does) once a
    job has saved a checkpoint; the same command again finishes every job exactly once."""
    sweep = tmp_path / "sweep"
    args = sweep_command(
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=2",
        # killed at its first checkpoint (step 2): 6 steps (over a second) to spare
        *tiny_sweep(sweep, tiny_run["data_dir"], steps=8),
        "threads=1",
        "callbacks.model_checkpoint.every_n_train_steps=2",
        "seed=1,2",
    )
    env = {**os.environ, "WANDB_MODE": "offline"}
    proc = cli.Popen(
        args,
        cwd=REPO,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline = time.time() + 600
        while not list(sweep.glob("*/checkpoints/last.ckpt")) and proc.poll() is None:
            assert time.time() < deadline, "no job saved a checkpoint in 10 min"
            time.sleep(0.2)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert not list(sweep.glob("*/done.json")), "the sweep ended before it was killed"
    again = cli.run(args, cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    assert again.returncode == 0, again.stderr[-3000:]
    resumed = again.stdout.count("resuming the interrupted job")
    assert resumed >= 1
    for job in (sweep / "0", sweep / "1"):
        assert torch.load(job / "checkpoints/last.ckpt", weights_only=True)["global_step"] == 8
        assert json.loads((job / "job.json").read_text())["state"] == "done"


def test_a_job_still_running_elsewhere_is_waited_for_not_trained_twice(tiny_run, tmp_path):
    """A driver SIGKILLed alone leaves its joblib workers running their jobs (measured: they
    finish them). The same command again must not train such a job a second time into the
    same folder: it waits for the job's lock, then finds it done. Here the test process plays
    the orphaned worker of job 0: it holds the job's lock, then finishes it and lets go."""
    from nmb_lightning.utils.fs import file_lock

    sweep = tmp_path / "sweep"
    args = sweep_command(
        *tiny_sweep(sweep, tiny_run["data_dir"], steps=2),
        "threads=1",
        "seed=1,2",
    )
    env = {**os.environ, "WANDB_MODE": "offline"}
    with file_lock(sweep / "0" / ".job.lock"):
        proc = cli.Popen(
            args, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        seen = []
        for line in proc.stdout:  # until job 0 says it waits
            seen.append(line)
            if "still running this job" in line:
                break
        assert any(f"{sweep / '0'}: another process is still running" in ln for ln in seen)
        (sweep / "0" / "done.json").write_text(json.dumps({"val/loss": 1.0}) + "\n")
    out, err = proc.communicate(timeout=900)
    assert proc.returncode == 0, err[-3000:]
    assert f"{sweep / '0'}: already done" in out
    assert not (sweep / "0" / "checkpoints").exists()  # job 0 was not trained again
    assert json.loads((sweep / "1" / "job.json").read_text())["state"] == "done"
