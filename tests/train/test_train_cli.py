"""``python -m nmb_lightning.train``: variants exit 0, resume continues exactly, wandb offline."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf
from PIL import Image

from nmb_lightning.data.preprocess import preprocess

from .. import cli
from ..conftest import REPO


@pytest.fixture(scope="module")
def cache(zoo_cache) -> Path:
    return zoo_cache


def train(
    run_dir: Path,
    *overrides: str,
    check: bool = True,
    kill: tuple[str, int] | None = None,
    fork: bool = True,
) -> subprocess.CompletedProcess:
    """``kill``: (moment, n) of tests/kill.py, a SIGKILL planted in the run; ``fork``: see
    tests/cli.py (False: a fresh interpreter, import-time output included)."""
    env = {**os.environ, "WANDB_MODE": "offline", "WANDB_SILENT": "true"}
    runner = ["tests.kill", kill[0], str(kill[1])] if kill else []
    res = cli.run(
        [
            sys.executable,
            "-m",
            *runner,
            "nmb_lightning.train",
            f"hydra.run.dir={run_dir}",
            *overrides,
        ],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        fork=fork,
    )
    if check:
        assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-3000:]
    return res


def tiny(cache: Path) -> list[str]:
    return [
        "data=cache",
        f"data.cache_dir={cache}",
        "data.embedder=zeros",
        "data.batch_size=4",
        "model.net.d=32",
        "model.net.layers=1",
        "model.net.ffn=64",
        "callbacks.blend_preview.steps=2",
    ]


@pytest.mark.parametrize(
    "variant",
    [
        ["+ablation=wo_rot", "trainer.fast_dev_run=true"],
        ["+ablation=wo_vel", "debug=fdr"],
        ["+ablation=only_rot", "debug=fdr"],
        ["model=anytop", "debug=fdr"],
        ["+ablation=none", "callbacks=ema", "trainer.fast_dev_run=true"],
    ],
    ids=["wo_rot", "wo_vel", "only_rot", "anytop", "none_ema"],
)
def test_fast_dev_run_variants(cache, tmp_path, variant):
    """What a Lightning user types (trainer.fast_dev_run=true) and our debug=fdr both reach
    Lightning's fast_dev_run: one training and one validation batch, then exit 0."""
    res = train(tmp_path / "run", *tiny(cache), *variant, "logger=none")
    assert "run directory" in res.stdout
    assert "Running in `fast_dev_run` mode" in res.stdout + res.stderr
    cfg = (tmp_path / "run" / "config.yaml").read_text()
    if variant[0].startswith("+ablation"):
        assert f"ablation: {variant[0].split('=')[1]}" in cfg
    if variant[0] == "model=anytop":  # the unconditioned baseline: no semantic encoder
        assert "kind: anytop" in cfg


@pytest.mark.slow
def test_paper_experiment_on_truebones(shared_data, tmp_path):
    cache = tmp_path / "cache"
    preprocess(shared_data / "truebones", cache, embedder="zeros", progress=False)
    res = train(
        tmp_path / "run",
        "experiment=paper",
        f"data.raw_dir={shared_data / 'truebones'}",
        f"data.cache_dir={cache}",
        "data.embedder=zeros",
        "data.num_workers=0",
        "trainer=cpu",
        "debug=fdr",
        "logger=none",
    )
    # the paper's network and data, not the quickstart's: H=128, L=4, FFN 1024, batch 10 of
    # 40-frame crops, read from the shared Truebones folder
    cfg = OmegaConf.load(tmp_path / "run" / "config.yaml")
    net = cfg.model.net
    assert (net.d, net.layers, net.heads, net.ffn) == (128, 4, 4, 1024)
    assert (cfg.data.batch_size, cfg.data.crop, cfg.data.raw_dir) == (
        10,
        40,
        str(shared_data / "truebones"),
    )
    assert "Running in `fast_dev_run` mode" in res.stdout + res.stderr


def _losses(run: Path) -> dict[int, float]:
    with open(run / "csv" / "metrics.csv") as fh:
        rows = [r for r in csv.DictReader(fh) if r.get("train/loss")]
    return {int(r["step"]): float(r["train/loss"]) for r in rows}


def _deterministic(cache: Path) -> list[str]:
    """Tiny deterministic CPU runs, checkpoint every 3 steps, every step logged."""
    return [
        *tiny(cache),
        "deterministic=true",
        "trainer.log_every_n_steps=1",
        "trainer.val_check_interval=1000",
        "callbacks.model_checkpoint.every_n_train_steps=3",
        "data.val_fraction=0",
    ]


def test_resume_continues_exactly(cache, tmp_path):
    common = _deterministic(cache)
    full = tmp_path / "full"
    train(full, *common, "trainer.max_steps=6")
    half = tmp_path / "half"
    train(half, *common, "trainer.max_steps=3")
    resumed = tmp_path / "resumed"
    train(resumed, *common, "trainer.max_steps=6", f"ckpt_path={half / 'checkpoints/last.ckpt'}")
    ckpt = torch.load(resumed / "checkpoints/last.ckpt", weights_only=False)
    assert ckpt["global_step"] == 6
    a, b = _losses(full), _losses(resumed)
    assert sorted(b) == [3, 4, 5]  # the resumed run logs the steps after its checkpoint
    for step in (3, 4, 5):
        assert b[step] == pytest.approx(a[step], rel=1e-5), (a, b)
    lr = ckpt["lr_schedulers"][0]
    assert lr["last_epoch"] == 6


def test_init_from_starts_a_new_run_from_the_weights_and_refuses_another_network(cache, tmp_path):
    """Fine-tuning: ``init_from=`` loads the weights (checked bit for bit through a step at
    lr 0), the step count and schedule start afresh; a different network is one line."""
    common = _deterministic(cache)
    base = tmp_path / "base"
    train(base, *common, "trainer.max_steps=3")
    start = base / "checkpoints/last.ckpt"
    tuned = tmp_path / "tuned"
    train(tuned, *common, "trainer.max_steps=1", "model.optimizer.lr=0", f"init_from={start}")
    before = torch.load(start, weights_only=True)["state_dict"]
    after = torch.load(tuned / "checkpoints/last.ckpt", weights_only=True)
    assert after["global_step"] == 1
    nets = [k for k in before if k.startswith("net.")]
    assert nets and all(torch.equal(before[k], after["state_dict"][k]) for k in nets)
    res = train(tmp_path / "other", *common, "model.net.d=16", f"init_from={start}", check=False)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert res.stderr.strip().splitlines()[-1] == (
        f"error: init_from={start}: its network differs from this run's: d=32 (this run 16)"
    )
    res = train(tmp_path / "both", *common, f"init_from={start}", f"ckpt_path={start}", check=False)
    assert res.returncode == 2 and "pass one" in res.stderr


def test_sigkill_mid_run_then_resume_matches_uninterrupted(cache, tmp_path):
    common = _deterministic(cache)
    full = tmp_path / "full"
    train(full, *common, "trainer.max_steps=6")
    run = tmp_path / "run"
    killed = train(run, *common, "trainer.max_steps=6", check=False, kill=("step", 5))
    assert killed.returncode == -9  # SIGKILL after step 5: at most the checkpoint interval lost
    ckpt = torch.load(run / "checkpoints/last.ckpt", weights_only=True)
    assert ckpt["global_step"] == 3
    train(
        tmp_path / "resumed",
        *common,
        "trainer.max_steps=6",
        f"ckpt_path={run / 'checkpoints/last.ckpt'}",
    )
    a, b = _losses(full), _losses(tmp_path / "resumed")
    for step in (3, 4, 5):
        assert b[step] == pytest.approx(a[step], rel=1e-5), (a, b)


def test_sigkill_during_checkpoint_save_keeps_the_previous_one(cache, tmp_path):
    common = [
        *tiny(cache),
        "trainer.val_check_interval=1000",
        "data.val_fraction=0",
        "callbacks.model_checkpoint.every_n_train_steps=2",
        "trainer.max_steps=6",
    ]
    run = tmp_path / "run"
    # saves at step 2 (step file, last) and step 4 (step file, last): die inside the 4th
    killed = train(run, *common, check=False, kill=("save", 4))
    assert killed.returncode == -9
    last = run / "checkpoints" / "last.ckpt"
    ckpt = torch.load(last, weights_only=True)  # complete, not truncated
    assert ckpt["global_step"] == 2
    assert (
        torch.load(run / "checkpoints" / "step0000004.ckpt", weights_only=True)["global_step"] == 4
    )
    train(tmp_path / "resumed", *common, f"ckpt_path={last}")
    again = torch.load(tmp_path / "resumed" / "checkpoints" / "last.ckpt", weights_only=True)
    assert again["global_step"] == 6  # continued from step 2 to the end


def test_wandb_offline_run(cache, tmp_path):
    run = tmp_path / "run"
    train(
        run,
        *tiny(cache),
        "logger=wandb",
        "trainer.max_steps=3",
        "trainer.log_every_n_steps=1",
        "trainer.val_check_interval=3",
    )
    offline = list((run / "wandb").glob("offline-run-*"))
    assert offline, list(run.rglob("*"))[:20]
    assert list(offline[0].glob("*.wandb"))
    assert (run / "csv" / "metrics.csv").exists()
    # the validation's blend strip: in the run folder and in wandb's media panel
    strip = run / "previews" / "step0000003.png"
    assert Image.open(strip).size[0] == 8 * 160
    media = list(offline[0].glob("files/media/images/val/blend_preview_*.png"))
    previews = sorted((run / "previews").glob("*.png"))
    assert len(media) == len(previews) >= 1 and min(m.stat().st_size for m in media) > 1000


def test_user_error_is_one_line(tmp_path):
    res = train(
        tmp_path / "run",
        "data=cache",
        f"data.cache_dir={tmp_path / 'nope'}",
        "logger=none",
        check=False,
    )
    assert res.returncode == 2
    assert res.stderr.strip().splitlines()[-1].startswith("error:")
    assert "no dataset cache" in res.stderr and "Traceback" not in res.stderr


@pytest.mark.slow
def test_ddp_on_two_cpu_processes(cache, tmp_path):
    """Lightning's DDP (trainer=ddp_cpu, 2 processes) trains and writes one run directory."""
    run = tmp_path / "run"
    res = train(
        run,
        *tiny(cache),
        "trainer=ddp_cpu",
        "trainer.max_steps=2",
        "trainer.val_check_interval=1000",
        "logger=csv",
    )
    assert (run / "checkpoints" / "last.ckpt").exists()
    assert res.stdout.count("run directory:") == 1  # printed by rank 0 only
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
