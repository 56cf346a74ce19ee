"""``python -m nmb_lightning.train``: train NMB (or the AnyTop baseline) with Hydra configs.

With no arguments it runs the ``quickstart`` experiment on the procedural zoo. Returns the
final validation loss, so Hydra sweepers can optimise it.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf, open_dict

from .cli import CONFIG_DIR, run_user_task

os.environ.setdefault("WANDB_MODE", "offline")  # no account needed; `wandb sync` later


def _instantiate_all(cfg: DictConfig | None) -> list:
    from hydra.utils import instantiate

    return [instantiate(c) for c in (cfg or {}).values() if c is not None and "_target_" in c]


def inference_config(cfg: DictConfig, datamodule) -> dict:
    """What a checkpoint must carry so blending and evaluation can rebuild the model alone."""
    from . import __version__

    net = OmegaConf.to_container(cfg.model.net, resolve=True)
    net.pop("_target_", None)
    data = OmegaConf.to_container(cfg.data, resolve=True)
    return {"code_version": __version__, "net": net,
            "diffusion_steps": int(cfg.model.diffusion_steps),
            "cache_dir": str(datamodule.cache_dir), "embedder": data.get("embedder", "minilm"),
            "temporal_window": int(data.get("temporal_window", 31)),
            "tpose_row": data.get("tpose_row", "self"),
            "max_joints": int(data.get("max_joints", 143)),
            "data_dir": str(datamodule.data_dir)}


def train(cfg: DictConfig) -> dict[str, float]:
    import lightning as L
    from hydra.utils import instantiate

    from .lit.checkpoint_io import AtomicCheckpointIO

    L.seed_everything(cfg.seed, workers=True)
    datamodule = instantiate(cfg.data)
    datamodule.prepare_data()
    datamodule.setup("fit")
    with open_dict(cfg):
        cfg.model.net.name_dim = datamodule.embedding_dim  # the data decides, never hard-coded
    module = instantiate(cfg.model)
    module.inference_config = inference_config(cfg, datamodule)
    loggers = _instantiate_all(cfg.get("logger"))
    trainer = instantiate(cfg.trainer, callbacks=_instantiate_all(cfg.get("callbacks")),
                          logger=loggers or False, plugins=[AtomicCheckpointIO()])
    out = Path(cfg.paths.output_dir)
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
    if trainer.is_global_zero and cfg.get("evaluate") is not None:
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
    """The evaluation protocol on this run's last checkpoint (``evaluate=`` options merged into
    conf/evaluate.yaml); metrics.json lands in the run directory, beside .hydra/."""
    from .evaluate import evaluate

    base = OmegaConf.load(Path(CONFIG_DIR) / "evaluate.yaml")
    for key in ("defaults", "hydra"):
        base.pop(key, None)
    ecfg = OmegaConf.merge(base, {"paths": cfg.paths}, cfg.evaluate or {},
                           {"ckpt_path": str(out / "checkpoints" / "last.ckpt"),
                            "out_dir": str(out)})
    record = evaluate(ecfg)
    flat = {}
    for r in record["results"]:
        for name, m in r["metrics"].items():
            flat[f"eval/{r['setting']}/{r['method']}/{name}"] = m["mean"]
    return flat


def _job_state(cfg: DictConfig) -> tuple[bool, Path]:
    """(inside a multirun, this job's directory)."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    hc = HydraConfig.get()
    return hc.mode == RunMode.MULTIRUN, Path(hc.runtime.output_dir)


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="train")
def main(cfg: DictConfig) -> float | None:
    import json

    from .utils.fs import atomic_write_text

    result: dict = {}
    multirun, job_dir = _job_state(cfg)
    done = job_dir / "done.json"
    if multirun and done.exists() and not cfg.get("rerun_done"):
        # re-running a sweep (same hydra.sweep.dir) fills in only the missing jobs
        print(f"{job_dir}: already done (rerun_done=true to train it again)")
        return json.loads(done.read_text()).get("val/loss")

    def task() -> int:
        result.update(train(cfg))
        return 0

    if multirun:  # one failing job must not stop the others: record it and go on
        try:
            code = run_user_task(task, debug=True)
        except Exception as exc:  # noqa: BLE001 - any failure of this job is its own
            msg = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
            atomic_write_text(job_dir / "failed.json", json.dumps({"error": msg}) + "\n")
            print(f"error: job {job_dir.name} failed: {msg}", file=sys.stderr)
            return None
        (job_dir / "failed.json").unlink(missing_ok=True)
        atomic_write_text(done, json.dumps(result, indent=1) + "\n")
        return result.get("val/loss")
    code = run_user_task(task, debug=bool(cfg.get("debug_errors")))
    if code:
        sys.exit(code)
    return result.get("val/loss")


if __name__ == "__main__":
    main()
