"""Load a trained model for inference from a Lightning checkpoint alone."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch

from ..model import MotionAutoencoder, build_model


class CheckpointError(ValueError):
    """A checkpoint that is missing or cannot be used for inference."""


@dataclass
class LoadedModel:
    """The network in eval mode plus what inference needs to know about its training."""

    net: MotionAutoencoder
    config: dict
    path: Path

    @property
    def cache_dir(self) -> Path:
        if not self.config.get("cache_dir"):
            raise CheckpointError(f"{self.path}: the checkpoint records no dataset cache (a "
                                  "converted reference checkpoint: convert with --cache-dir)")
        return Path(self.config["cache_dir"])

    @property
    def max_joints(self) -> int:
        return int(self.config.get("max_joints", 143))

    @property
    def is_nmb(self) -> bool:
        return self.net.encoder is not None


def _config_from_run(path: Path) -> dict:
    """Checkpoints from before the config was embedded: read the run's config.yaml."""
    from omegaconf import OmegaConf

    for cfg_path in (path.parent.parent / "config.yaml", path.parent / "config.yaml"):
        if cfg_path.exists():
            cfg = OmegaConf.load(cfg_path)
            net = OmegaConf.to_container(cfg.model.net, resolve=False)
            net.pop("_target_", None)
            data = cfg.data
            cache = data.get("cache_dir") or str(Path(str(data.data_dir)) / "cache" / (
                "zoo" if data.raw_dir == "zoo" else Path(str(data.raw_dir)).name))
            return {"net": net, "diffusion_steps": int(cfg.model.diffusion_steps),
                    "cache_dir": cache, "embedder": data.get("embedder", "minilm"),
                    "temporal_window": int(data.get("temporal_window", 31)),
                    "tpose_row": data.get("tpose_row", "self"),
                    "max_joints": int(data.get("max_joints", 143)),
                    "data_dir": str(data.data_dir)}
    raise CheckpointError(f"{path}: the checkpoint carries no model config and no config.yaml "
                          "was found beside its run; it was not written by nmb_lightning.train")


def load_checkpoint(path: str | Path, device: str | torch.device = "cpu") -> LoadedModel:
    """The network of ``path`` with its weights (EMA weights where the run averaged them)."""
    path = Path(path).expanduser()
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint (pass ckpt_path=<run>/checkpoints/"
                              "last.ckpt)")
    try:
        ckpt = torch.load(path, map_location=device, weights_only=True)
    except Exception as exc:  # a truncated or foreign file: say so in one line
        raise CheckpointError(f"{path}: not a readable checkpoint ({type(exc).__name__}: "
                              f"{str(exc).splitlines()[0][:120]})") from None
    if "state_dict" not in ckpt:
        raise CheckpointError(f"{path}: not a Lightning checkpoint (no state_dict)")
    config = ckpt.get("nmb") or _config_from_run(path)
    net = build_model(**config["net"])
    state = {}
    for k, v in ckpt["state_dict"].items():
        if k.startswith("net."):
            state[k[4:].replace("_orig_mod.", "")] = v
    try:
        net.load_state_dict(state)
    except RuntimeError as exc:
        raise CheckpointError(f"{path}: weights do not fit the recorded model config "
                              f"({str(exc).splitlines()[0][:160]})") from None
    net.to(device).eval()
    return LoadedModel(net, config, path)
