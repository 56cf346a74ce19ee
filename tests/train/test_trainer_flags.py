"""Any Lightning Trainer flag is a ``trainer.<flag>=…`` override, validated by Lightning."""

from __future__ import annotations

import inspect

import lightning as L
import pytest
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate
from omegaconf import OmegaConf

from nmb_lightning.utils.config import CONFIG_DIR

BUILT_BY_TRAIN = {"self", "logger", "callbacks", "plugins"}  # train.py passes these


def _trainer_cfg(*overrides: str):
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        cfg = compose("train", overrides=list(overrides))
    return cfg.trainer


def test_every_trainer_flag_is_in_the_config():
    flags = set(inspect.signature(L.Trainer.__init__).parameters) - BUILT_BY_TRAIN
    keys = set(OmegaConf.to_container(_trainer_cfg(), resolve=False)) - {"_target_"}
    assert flags - keys == set(), "conf/trainer/default.yaml misses Trainer flags"
    assert keys - flags == set(), "conf/trainer/default.yaml names flags Trainer lacks"


@pytest.mark.parametrize(
    "override, attr, value",
    [
        ("trainer.fast_dev_run=true", "fast_dev_run", True),
        ("trainer.accumulate_grad_batches=3", "accumulate_grad_batches", 3),
        ("trainer.limit_train_batches=5", "limit_train_batches", 5),
    ],
)
def test_lightning_flags_override_and_reach_the_trainer(override, attr, value, tmp_path):
    cfg = _trainer_cfg(override, f"paths.output_dir={tmp_path}", "deterministic=false")
    trainer = instantiate(cfg, logger=False)
    assert getattr(trainer, attr) == value


def test_a_bad_flag_value_is_one_line_before_any_data_work(tmp_path):
    from .test_bad_configs import _run

    res = _run(
        "nmb_lightning.train",
        "trainer.precision=banana",
        "logger=none",
        f"data.data_dir={tmp_path / 'never'}",
        tmp=tmp_path,
    )
    assert res.returncode == 2, res.stderr[-2000:]
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("error:")]
    assert lines == [lines[0]] and "trainer: Precision 'banana' is invalid" in lines[0]
    assert "Traceback" not in res.stderr and not (tmp_path / "never").exists()
