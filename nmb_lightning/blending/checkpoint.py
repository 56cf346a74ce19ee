"""Load a trained model for inference from a Lightning checkpoint alone."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch

from ..data.cache import CacheError, MotionCache, open_cache
from ..model import MotionAutoencoder, build_model
from ..model.inference_config import InferenceConfig
from ..pretrained import PretrainedError, is_pretrained, path_of


class CheckpointError(ValueError):
    """A checkpoint that is missing or cannot be used for inference."""


@dataclass
class LoadedModel:
    """The network in eval mode plus the checkpoint's inference contract."""

    net: MotionAutoencoder
    config: InferenceConfig
    path: Path

    @property
    def max_joints(self) -> int:
        return self.config.max_joints

    def open_cache(
        self, override: str | Path | None = None, *, required: bool = False, zoo: bool = True
    ) -> MotionCache | None:
        """The dataset cache: ``override``, else the training cache where the checkpoint says
        it was. None when that is gone and the checkpoint can do without it (it carries its
        characters' statistics); ``required`` (cached clips, evaluation) makes that an error.
        A shipped zoo model's zoo cache is built on first use unless ``zoo`` is false (BVH
        files alone need none)."""
        where = override or self.config.cache_dir
        if where is None and zoo and self.config.source.get("zoo_seed") is not None:
            where = _zoo_cache(int(self.config.source["zoo_seed"]), self.config.embedder)
        if where is not None and (override or Path(where).exists()):
            try:
                return open_cache(Path(where).expanduser())
            except CacheError as exc:
                raise CacheError(f"the dataset cache cannot be used: {exc}") from None
        if required or not self.config.characters:
            said = (
                f"its training cache {where} is not on this machine"
                if where
                else "it records no dataset cache"
            )
            raise CheckpointError(
                f"{self.path}: {said}; pass cache_dir=<a cache of its "
                "dataset>" + ("" if required else " or BVH files")
            )
        return None


def _zoo_cache(seed: int, embedder: str) -> Path:
    """The procedural zoo's cache in the user's data folder, generated and preprocessed on
    first use as training does (a shipped zoo model then blends cached zoo clips at once)."""
    from ..data.datamodule import MotionDataModule

    dm = MotionDataModule(raw_dir="zoo", zoo_seed=seed, embedder=embedder)
    dm.prepare_data()
    return dm.cache_dir


def _config_from_run(path: Path) -> dict:
    """Checkpoints from before the config was embedded: read the run's config.yaml."""
    from omegaconf import OmegaConf

    for cfg_path in (path.parent.parent / "config.yaml", path.parent / "config.yaml"):
        if cfg_path.exists():
            cfg = OmegaConf.load(cfg_path)
            net = OmegaConf.to_container(cfg.model.net, resolve=False)
            net.pop("_target_", None)
            data = cfg.data
            cache = data.get("cache_dir") or str(
                Path(str(data.data_dir))
                / "cache"
                / ("zoo" if data.raw_dir == "zoo" else Path(str(data.raw_dir)).name)
            )
            return {
                k: v
                for k, v in {
                    "net": net,
                    "diffusion_steps": int(cfg.model.diffusion_steps),
                    "cache_dir": cache,
                    "embedder": data.get("embedder"),
                    "temporal_window": data.get("temporal_window"),
                    "tpose_row": data.get("tpose_row"),
                    "max_joints": data.get("max_joints"),
                    "data_dir": str(data.data_dir),
                }.items()
                if v is not None
            }
    raise CheckpointError(
        f"{path}: the checkpoint carries no model config and no config.yaml "
        "was found beside its run; it was not written by nmb_lightning.train"
    )


def load_checkpoint(path: str | Path, device: str | torch.device = "cpu") -> LoadedModel:
    """The network of ``path`` with its weights (EMA weights where the run averaged them);
    ``pretrained:<name>`` is a model shipped in the package (:mod:`nmb_lightning.pretrained`)."""
    if is_pretrained(path):
        try:
            path = path_of(path)
        except PretrainedError as exc:
            raise CheckpointError(str(exc)) from None
    path = Path(path).expanduser()
    if not path.is_file():
        raise CheckpointError(
            f"{path}: no such checkpoint (pass ckpt_path=<run>/checkpoints/last.ckpt)"
        )
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # a truncated or foreign file: say so in one line
        raise CheckpointError(
            f"{path}: not a readable checkpoint ({type(exc).__name__}: "
            f"{str(exc).splitlines()[0][:120]})"
        ) from None
    if "state_dict" not in ckpt:
        raise CheckpointError(f"{path}: not a Lightning checkpoint (no state_dict)")
    config = InferenceConfig.from_dict(ckpt.get("nmb") or _config_from_run(path))
    net = build_model(**config.net)
    state = {}
    for k, v in ckpt["state_dict"].items():
        if k.startswith("net."):
            state[k[4:].replace("_orig_mod.", "")] = v
    try:
        net.load_state_dict(state)
    except RuntimeError as exc:
        raise CheckpointError(
            f"{path}: weights do not fit the recorded model config "
            f"({str(exc).splitlines()[0][:160]})"
        ) from None
    net.to(device).eval()
    return LoadedModel(net, config, path)
