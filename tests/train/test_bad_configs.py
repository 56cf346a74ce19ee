"""Config mistakes get a clear message that lists the valid choices, and no traceback."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from .. import cli
from ..conftest import REPO


def _run(*args: str, tmp) -> subprocess.CompletedProcess:
    env = {**os.environ, "WANDB_MODE": "offline", "NMB_LOG_DIR": str(tmp)}
    env.pop("HYDRA_FULL_ERROR", None)
    return cli.run(
        [sys.executable, "-m", *args],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.mark.parametrize(
    "args, expected",
    [
        (
            ("nmb_lightning.train", "+ablation=wo_pos"),
            ["ablation/wo_pos", "none", "wo_rot", "wo_vel"],
        ),
        (("nmb_lightning.train", "-m", "sweep=table9"), ["sweep/table9", "feature_ablation_zoo"]),
        (("nmb_lightning.train", "-m", "hparams_search=big"), ["hparams_search/big", "nmb_zoo"]),
        (
            ("nmb_lightning.evaluate", "ckpt_path=x.ckpt", "+schedule=cubic"),
            ["schedule/cubic", "ease", "ease2", "linear", "constant"],
        ),
        (
            ("nmb_lightning.blend", "ckpt_path=x.ckpt", "ref=a", "tgt=b", "+schedule=cubic"),
            ["schedule/cubic", "linear"],
        ),
    ],
    ids=["ablation", "sweep", "hparams_search", "evaluate_schedule", "blend_schedule"],
)
def test_unknown_group_choices_list_the_valid_ones(args, expected, tmp_path):
    res = _run(*args, tmp=tmp_path)
    assert res.returncode != 0
    for word in expected:
        assert word in res.stderr + res.stdout, word
    assert "Traceback" not in res.stderr


def test_a_bad_optuna_search_space_is_one_line_with_exit_2(tmp_path):
    res = _run(
        "nmb_lightning.train",
        "-m",
        "hparams_search=nmb_zoo",
        "hydra.sweeper.params={model.optimizer.lr:0.001}",
        f"hydra.sweep.dir={tmp_path / 'study'}",
        tmp=tmp_path,
    )
    assert res.returncode == 2, res.stderr[-2000:]
    line = res.stderr.strip().splitlines()[-1]
    assert line.startswith("error: search space model.optimizer.lr") and "choice(" in line
    assert "Traceback" not in res.stderr


def test_resuming_from_a_missing_checkpoint_fails_at_once(tmp_path):
    res = _run("nmb_lightning.train", f"ckpt_path={tmp_path / 'gone.ckpt'}", tmp=tmp_path)
    assert res.returncode == 2
    assert res.stderr.strip().splitlines()[-1] == (
        f"error: ckpt_path={tmp_path / 'gone.ckpt'}: no such checkpoint file"
    )
