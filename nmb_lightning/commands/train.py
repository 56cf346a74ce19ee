"""``python -m nmb_lightning.train``: train NMB (or the AnyTop baseline) with Hydra configs.

With no arguments it runs the ``quickstart`` experiment on the procedural zoo. Returns the
run's metrics, so sweepers (Optuna) can optimise any of them.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import hydra
from omegaconf import DictConfig, OmegaConf, open_dict

from .common import CONFIG_DIR, quiet_library_notes, set_threads

if TYPE_CHECKING:
    from ..model.inference_config import InferenceConfig

os.environ.setdefault("WANDB_MODE", "offline")  # no account needed; `wandb sync` later


def _instantiate_all(cfg: DictConfig | None) -> list:
    from hydra.utils import instantiate

    return [instantiate(c) for c in (cfg or {}).values() if c is not None and "_target_" in c]


def inference_config(cfg: DictConfig, datamodule) -> InferenceConfig:
    """What a checkpoint must carry so blending and evaluation can rebuild the model alone,
    the trained characters' normalisation included (a raw BVH of one of them blends without
    the training cache)."""
    from .. import __version__
    from ..model.inference_config import InferenceConfig

    net = OmegaConf.to_container(cfg.model.net, resolve=True)
    net.pop("_target_", None)
    data = OmegaConf.to_container(cfg.data, resolve=True)
    chars = dict(datamodule.cache.characters)  # the checkpoint keeps topology + statistics
    defaults = InferenceConfig(net={})
    return InferenceConfig(
        net=net,
        diffusion_steps=int(cfg.model.diffusion_steps),
        embedder=data.get("embedder", defaults.embedder),
        temporal_window=int(data.get("temporal_window", defaults.temporal_window)),
        tpose_row=data.get("tpose_row", defaults.tpose_row),
        max_joints=int(data.get("max_joints", defaults.max_joints)),
        cache_dir=str(datamodule.cache_dir),
        data_dir=str(datamodule.data_dir),
        code_version=__version__,
        characters=chars,
    )


def _load_initial_weights(module, start, cfg: DictConfig) -> None:
    """Fine-tuning: copy ``start``'s weights (its averaged ones where it kept them) into the
    new run's network. The architecture must be the one this run configures; a difference is
    one line naming the keys, since a partial load would silently train something else."""
    net = OmegaConf.to_container(cfg.model.net, resolve=True)
    net.pop("_target_", None)
    theirs = dict(start.config.net)
    differ = sorted(
        k for k in set(net) | set(theirs) if k in net and k in theirs and net[k] != theirs[k]
    )
    if differ:
        said = ", ".join(f"{k}={theirs[k]!r} (this run {net[k]!r})" for k in differ)
        raise ValueError(f"init_from={cfg.init_from}: its network differs from this run's: {said}")
    module.net.load_state_dict(start.net.state_dict())
    print(f"initial weights: {start.path}")


def train(cfg: DictConfig) -> dict[str, float]:
    import lightning as L
    from hydra.utils import instantiate

    from ..lit.checkpoint_io import AtomicCheckpointIO

    if cfg.get("ckpt_path") and not Path(cfg.ckpt_path).is_file():  # before any data work
        raise FileNotFoundError(f"ckpt_path={cfg.ckpt_path}: no such checkpoint file")
    if cfg.get("ckpt_path") and cfg.get("init_from"):
        raise ValueError("ckpt_path= resumes a run and init_from= starts a new one: pass one")
    start = None  # fine-tuning's weights, loaded before any data work: a bad file fails first
    if cfg.get("init_from"):
        from ..blending.checkpoint import load_checkpoint

        start = load_checkpoint(cfg.init_from)
    L.seed_everything(cfg.seed, workers=True)
    loggers = _instantiate_all(cfg.get("logger"))
    callbacks = _instantiate_all(cfg.get("callbacks"))
    pruning = None
    if cfg.get("optuna_trial") is not None:  # a trial of hydra/sweeper=optuna
        from ..sweeps.optuna import job_pruning_callback

        pruning = job_pruning_callback(int(cfg.optuna_trial))
        callbacks.append(pruning)
    # the Trainer first: a bad trainer.<flag> fails before any data work
    trainer = instantiate(
        cfg.trainer, callbacks=callbacks, logger=loggers or False, plugins=[AtomicCheckpointIO()]
    )
    datamodule = instantiate(cfg.data)
    datamodule.prepare_data()
    datamodule.setup("fit")
    with open_dict(cfg):
        cfg.model.net.name_dim = datamodule.embedding_dim  # the data decides, never hard-coded
    module = instantiate(cfg.model)
    module.inference_config = inference_config(cfg, datamodule)
    if start is not None:
        _load_initial_weights(module, start, cfg)
    out = Path(cfg.paths.output_dir)
    if trainer.is_global_zero:  # DDP ranks share the job's directory
        OmegaConf.save(cfg, out / "config.yaml", resolve=True)
    try:
        if cfg.get("validate_first") and not cfg.get("ckpt_path"):
            first = trainer.validate(module, datamodule=datamodule, verbose=False)
            if first and trainer.is_global_zero:
                print(f"initial val/loss: {first[0]['val/loss']:.4f}")
        trainer.fit(module, datamodule=datamodule, ckpt_path=cfg.get("ckpt_path"))
    finally:
        for lg in loggers:
            if type(lg).__name__ == "WandbLogger":
                import wandb

                wandb.finish()
    metrics = {k: float(v) for k, v in trainer.callback_metrics.items()}
    if pruning is not None and pruning.pruned_at is not None:
        metrics.update(pruned=True, pruned_at_step=pruning.pruned_at)
    elif trainer.is_global_zero and cfg.get("evaluate") is not None:
        metrics.update(_evaluate_run(cfg, out))
    if trainer.is_global_zero:
        print(f"\nrun directory: {out}")
        ckpt = out / "checkpoints" / "last.ckpt"
        if ckpt.exists():
            print(f"checkpoint:    {ckpt}")
        print(f"config:        {out / 'config.yaml'}")
        if "val/loss" in metrics:
            print(f"final val/loss: {metrics['val/loss']:.4f}")
    return metrics


def _evaluate_run(cfg: DictConfig, out: Path) -> dict[str, float]:
    """The evaluation protocol on this run's last checkpoint, through the evaluate CLI's own
    path (its config with this run's ``evaluate=`` options); metrics.json lands in the run
    directory, beside .hydra/."""
    from ..blending import load_checkpoint
    from ..evaluation.runner import evaluate_model, evaluation_config, flat_metrics

    ckpt = out / "checkpoints" / "last.ckpt"
    ecfg = evaluation_config(cfg.evaluate, paths=cfg.paths, ckpt_path=str(ckpt), out_dir=str(out))
    return flat_metrics(evaluate_model(load_checkpoint(ckpt, ecfg.device), ecfg))


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="train")
def main(cfg: DictConfig) -> dict | None:
    """Returns the run's metrics (val/loss, eval/...; ``pruned`` for a pruned Optuna trial)."""
    from .common import job_state, run_cli_job

    set_threads(cfg.get("threads"))
    quiet_library_notes()

    def run() -> dict | None:
        return run_cli_job(
            lambda: train(_resume_interrupted_job(cfg)),
            debug=bool(cfg.get("debug_errors")),
            rerun_done=bool(cfg.get("rerun_done")),
            is_writer=_is_rank_zero,
        )

    if not job_state()[0]:
        return run()
    from ..sweeps.ddp import isolated_job, patch_lightning_for_multirun

    patch_lightning_for_multirun()
    with isolated_job():
        return run()


def _resume_interrupted_job(cfg: DictConfig) -> DictConfig:
    """A multirun job whose earlier attempt was killed (its driver SIGKILLed, the machine
    lost) continues from its own ``last.ckpt`` instead of training again from step 0 -- but
    only when that attempt ran this very config; otherwise the job starts afresh. A finished
    job never gets here (``done.json``), and ``rerun_done=true`` always starts afresh."""
    from .common import job_state

    multirun, job_dir = job_state()
    last = job_dir / "checkpoints" / "last.ckpt"
    saved = job_dir / "config.yaml"
    if not multirun or cfg.get("ckpt_path") or cfg.get("rerun_done") or not last.is_file():
        return cfg
    if not saved.is_file() or _comparable(OmegaConf.load(saved)) != _comparable(cfg):
        print(f"{job_dir}: an earlier attempt with another config is there; starting afresh")
        return cfg
    print(f"{job_dir}: resuming the interrupted job from {last}")
    with open_dict(cfg):
        cfg.ckpt_path = str(last)
    return cfg


def _comparable(cfg: DictConfig) -> dict:
    """The config as the job wrote it, less what the run itself fills in."""
    out = OmegaConf.to_container(cfg, resolve=True)
    out.pop("ckpt_path", None)
    out.get("model", {}).get("net", {}).pop("name_dim", None)
    return out


def _is_rank_zero() -> bool:
    from lightning.fabric.utilities.rank_zero import rank_zero_only

    return getattr(rank_zero_only, "rank", 0) == 0


if __name__ == "__main__":
    main()
