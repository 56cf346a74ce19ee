"""Models that ship inside the package, loadable by name (``ckpt_path=pretrained:zoo``).

A shipped model is a weights-only file: the network's weights and its inference contract
(:class:`~nmb_lightning.model.inference_config.InferenceConfig`, with every trained
character's statistics, so BVH files blend without a cache), plus the record of how it was
trained. It loads with ``torch.load(weights_only=True)`` like every checkpoint here.
"""

from __future__ import annotations

from pathlib import Path

import torch

PREFIX = "pretrained:"
HERE = Path(__file__).resolve().parent
# name -> (file, what it is)
MODELS = {
    "zoo": (
        "zoo.pt",
        "the CPU recipe experiment=zoo_smooth trained on the procedural zoo (reports/pretrained/)",
    ),
}


class PretrainedError(ValueError):
    """An unknown or missing shipped model."""


def is_pretrained(spec: str | Path) -> bool:
    return str(spec).startswith(PREFIX)


def path_of(spec: str | Path) -> Path:
    """The file of ``pretrained:<name>``."""
    name = str(spec)[len(PREFIX) :]
    if name not in MODELS:
        raise PretrainedError(
            f"{spec}: no such shipped model (choose {', '.join(PREFIX + n for n in MODELS)})"
        )
    path = HERE / MODELS[name][0]
    if not path.is_file():
        raise PretrainedError(f"{spec}: its weights {path} are not installed with this package")
    return path


def export_weights(ckpt: str | Path, out: str | Path, record: dict | None = None) -> Path:
    """A training checkpoint → a shipped model: the network's weights (``net.*``; no optimiser,
    no RNG states) and its inference config without this machine's paths, written atomically.
    ``record``: plain data describing the run (config, commit, wall time)."""
    from ..utils.fs import atomic_torch_save

    ckpt = torch.load(Path(ckpt), map_location="cpu", weights_only=True)
    nmb = dict(ckpt["nmb"])
    nmb["cache_dir"] = nmb["data_dir"] = None  # the user's zoo is built where they keep data
    data = ckpt.get("datamodule_hyper_parameters") or {}
    if data.get("raw_dir") == "zoo":  # cached zoo clips: the zoo is regenerated on first use
        nmb["source"] = {**(nmb.get("source") or {}), "zoo_seed": int(data.get("zoo_seed", 0))}
    state = {k: v for k, v in ckpt["state_dict"].items() if k.startswith("net.")}
    payload = {
        "state_dict": state,
        "nmb": nmb,
        "record": record or {},
        "global_step": ckpt.get("global_step"),
    }
    out = Path(out)
    atomic_torch_save(payload, out)
    return out


__all__ = ["MODELS", "PREFIX", "PretrainedError", "export_weights", "is_pretrained", "path_of"]
