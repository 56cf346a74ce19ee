"""Weights of the released NMB code (``mmlab-cv/neural_motion_blending``) ↔ ours.

The two networks compute the same function (pinned by ``tests/model/test_reference_conformance.py``
against the reference's golden outputs) with parameters partitioned differently: the reference
keeps separate q/k/v projections in spatial attention where we fuse them, and names every block
its own way. :func:`from_reference` maps a reference ``state_dict`` onto
:func:`~nmb_lightning.model.build_model`'s, :func:`to_reference` maps back, and
:func:`reference_config` reads the model's shape from the reference weights themselves.

``nmb-convert-reference <model.pt> [--args args.json] --out <model.ckpt>``
writes a checkpoint that ``blend``/``evaluate`` load like one of ours.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

import torch

ENC, DEC = "semantic_encoder", "stochastic_decoder"


class ReferenceWeightsError(ValueError):
    """A state dict that is not (or not entirely) the released NMB model's."""


def _renames(layers: int, head_depth: int, pool: str) -> dict[str, str]:
    """reference key -> our key, for every parameter that maps one to one."""
    out: dict[str, str] = {}
    embed = {
        "root_embedding": "root",
        "joint_embedding": "joint",
        "tpos_root_embedding": "rest_root",
        "tpos_joint_embedding": "rest_joint",
        "text_embedding": "names.1",
    }
    layer = {
        "spatial_attn.model.output_layer": "spatial.out",
        "spatial_norm": "norm_s",
        "temporal_attn.model.out_proj": "temporal.out",
        "temporal_norm": "norm_t",
        "ffn.0": "ffn.0",
        "ffn.3": "ffn.3",
        "ffn_norm": "norm_f",
    }
    tables = {"topo_q": "dist_q", "topo_k": "dist_k", "edge_q": "rel_q", "edge_k": "rel_k"}
    modulation = {
        "cross_attn.query_projector.0": "modulation.gate.0",
        "cross_attn.query_projector.1": "modulation.gate.1",
        "cross_attn.query_projector.3": "modulation.gate.3",
        "cross_attn.value_map": "modulation.value",
        "cross_attn.out_proj": "modulation.out",
        "cross_norm": "norm_m",
        "timestep_embed": "time",
    }
    for ref, ours, decoder in ((ENC, "encoder", False), (DEC, "decoder", True)):
        for a, b in embed.items():
            for p in ("weight", "bias"):
                out[f"{ref}.input_process.{a}.{p}"] = f"{ours}.embed.{b}.{p}"
        for n in range(layers):
            src, dst = f"{ref}.backbone.layers.{n}", f"{ours}.layers.{n}"
            blocks = {**layer, **(modulation if decoder else {})}
            for a, b in blocks.items():
                for p in ("weight", "bias"):
                    out[f"{src}.{a}.{p}"] = f"{dst}.{b}.{p}"
            out[f"{src}.temporal_attn.model.in_proj_weight"] = f"{dst}.temporal.qkv.weight"
            out[f"{src}.temporal_attn.model.in_proj_bias"] = f"{dst}.temporal.qkv.bias"
            for a, b in tables.items():
                out[f"{src}.spatial_attn.model.graph_embed.{a}.weight"] = (
                    f"{dst}.spatial.tables.{b}"
                )
    # the projection head: Linear, GELU, Dropout, ... — the Linears sit at indices 0, 3, 6, …
    for k in range(head_depth):
        for p in ("weight", "bias"):
            out[f"{ENC}.projection_head.{3 * k}.{p}"] = f"encoder.head.{3 * k}.{p}"
    if pool == "virtual":
        out[f"{ENC}.v_joint_emb"] = "encoder.virtual"
    for a, b in (("root_dembedding", "root_head"), ("joint_dembedding", "joint_head")):
        for p in ("weight", "bias"):
            out[f"output_process.{a}.{p}"] = f"decoder.{b}.{p}"
    return out


def _fused(layers: int) -> dict[str, str]:
    """our fused spatial q/k/v key -> the reference's key pattern ({} = q, k or v)."""
    out = {}
    for ref, ours in ((ENC, "encoder"), (DEC, "decoder")):
        for n in range(layers):
            for p in ("weight", "bias"):
                out[f"{ours}.layers.{n}.spatial.qkv.{p}"] = (
                    f"{ref}.backbone.layers.{n}.spatial_attn.model.linear_{{}}.{p}"
                )
    return out


def _count_layers(state: Mapping[str, torch.Tensor], prefix: str) -> int:
    ids = {
        int(m.group(1))
        for k in state
        if (m := re.match(re.escape(prefix) + r"\.backbone\.layers\.(\d+)\.", k))
    }
    return max(ids) + 1 if ids else 0


def reference_config(state: Mapping[str, torch.Tensor], args: Mapping | None = None) -> dict:
    """:func:`~nmb_lightning.model.build_model` keyword arguments for a reference state dict.

    Shapes give width, depths, FFN size, name-embedding width, head depth and the pooling;
    the head count is not in the weights and comes from the reference's ``args`` (default 4).
    """
    args = dict(args or {})
    key = f"{ENC}.input_process.root_embedding.weight"
    if key not in state:
        raise ReferenceWeightsError(
            f"{key}: missing; not a state dict of the released NMB "
            "model (MoDiffAE with a semantic encoder)"
        )
    d, n_feat = state[key].shape
    if n_feat != 13:
        raise ReferenceWeightsError(
            f"{key}: {n_feat} input features; nmb_lightning's representation has 13"
        )
    enc_layers, dec_layers = _count_layers(state, ENC), _count_layers(state, DEC)
    if enc_layers != dec_layers:
        raise ReferenceWeightsError(
            f"{ENC}.backbone.layers: {enc_layers} encoder and {dec_layers} decoder layers; "
            "nmb_lightning builds both networks with the same depth"
        )
    if f"{DEC}.backbone.layers.0.cross_attn.query_projector.0.weight" not in state:
        raise ReferenceWeightsError(
            f"{DEC}.backbone.layers.0.cross_attn.query_projector.0.weight: missing; only the "
            "'semantic_modulation' conditioning maps onto nmb_lightning's decoder"
        )
    head = sorted(
        int(m.group(1))
        for k in state
        if (m := re.match(rf"{ENC}\.projection_head\.(\d+)\.weight$", k))
    )
    if not head:
        raise ReferenceWeightsError(
            f"{ENC}.projection_head: a single-Linear head "
            "(projection_head_depth 0) has no counterpart here"
        )
    virtual = state.get(f"{ENC}.v_joint_emb")
    heads = int(args.get("num_heads", args.get("heads", 4)))
    if d % heads:
        raise ReferenceWeightsError(f"width {d} is not divisible by {heads} heads")
    return {
        "name_dim": int(state[f"{ENC}.input_process.text_embedding.weight"].shape[1]),
        "kind": "nmb",
        "d": int(d),
        "layers": enc_layers,
        "heads": heads,
        "ffn": int(state[f"{ENC}.backbone.layers.0.ffn.0.weight"].shape[0]),
        "dropout": float(args.get("dropout", 0.1)),
        "modulation": "inside",
        "head_depth": len(head),
        "bias_form": "key_i",
        "shared_tables": False,
        "pool": "virtual" if virtual is not None else "mean",
        "virtual_joints": int(virtual.shape[0]) if virtual is not None else 5,
    }


def from_reference(
    state: Mapping[str, torch.Tensor], config: Mapping | None = None
) -> dict[str, torch.Tensor]:
    """Our state dict from a reference one; every reference key must be used.

    Raises :class:`ReferenceWeightsError` naming the first key that has no counterpart (or
    the first expected key that is missing).
    """
    state = {k.removeprefix("module."): v for k, v in state.items()}
    cfg = dict(config or reference_config(state))
    renames = _renames(cfg["layers"], cfg["head_depth"], cfg.get("pool", "mean"))
    fused = _fused(cfg["layers"])
    used: set[str] = set()
    out: dict[str, torch.Tensor] = {}
    for ref, ours in renames.items():
        if ref not in state:
            raise ReferenceWeightsError(f"{ref}: missing from the reference state dict")
        out[ours] = state[ref]
        used.add(ref)
    for ours, pattern in fused.items():
        parts = []
        for c in "qkv":
            key = pattern.format(c)
            if key not in state:
                raise ReferenceWeightsError(f"{key}: missing from the reference state dict")
            parts.append(state[key])
            used.add(key)
        out[ours] = torch.cat(parts, dim=0)
    extra = [k for k in state if k not in used]
    if extra:
        raise ReferenceWeightsError(
            f"{extra[0]}: no counterpart in nmb_lightning's model ({len(extra)} unmapped key(s))"
        )
    return {k: v.detach().clone().float() for k, v in out.items()}


def to_reference(state: Mapping[str, torch.Tensor], config: Mapping) -> dict[str, torch.Tensor]:
    """The reference's state dict from ours (the inverse of :func:`from_reference`)."""
    renames = _renames(config["layers"], config["head_depth"], config.get("pool", "mean"))
    inverse = {ours: ref for ref, ours in renames.items()}
    fused = _fused(config["layers"])
    out: dict[str, torch.Tensor] = {}
    for key, value in state.items():
        if key in inverse:
            out[inverse[key]] = value.detach().clone()
        elif key in fused:
            for c, part in zip("qkv", value.chunk(3, dim=0), strict=True):
                out[fused[key].format(c)] = part.detach().clone()
        else:
            raise ReferenceWeightsError(f"{key}: no counterpart in the released NMB model")
    return out


def load_reference_state(path: str | Path) -> dict[str, torch.Tensor]:
    """A reference ``model*.pt`` (a plain state dict, or one under ``model``/``state_dict``)."""
    path = Path(path).expanduser()
    try:
        obj = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise ReferenceWeightsError(f"{path}: no such file") from None
    except Exception as exc:
        raise ReferenceWeightsError(
            f"{path}: not a readable PyTorch file ({type(exc).__name__}: "
            f"{str(exc).splitlines()[0][:120]})"
        ) from None
    for key in ("model", "state_dict", "model_state_dict"):
        if isinstance(obj, dict) and isinstance(obj.get(key), dict):
            obj = obj[key]
    if not isinstance(obj, dict) or not all(isinstance(v, torch.Tensor) for v in obj.values()):
        raise ReferenceWeightsError(f"{path}: not a state dict of tensors")
    return obj


def convert_checkpoint(
    src: str | Path,
    out: str | Path,
    *,
    args_path: str | Path | None = None,
    cache_dir: str | None = None,
    embedder: str = "t5-base",
    diffusion_steps: int = 100,
) -> dict:
    """Write a checkpoint of ours from a reference ``model*.pt`` (+ its ``args.json``).

    The result loads with :func:`~nmb_lightning.blending.checkpoint.load_checkpoint`; the
    reference conditions joints on t5-base name embeddings (768-d), so it blends on a cache
    whose name embeddings have that width.
    """
    import json

    from ..utils.fs import atomic_path

    src = Path(src).expanduser()
    state = load_reference_state(src)
    args_file = Path(args_path) if args_path else src.parent / "args.json"
    args = json.loads(args_file.read_text()) if args_file.is_file() else {}
    cfg = reference_config(state, args)
    ours = from_reference(state, cfg)
    window = int(args.get("temporal_window", 31))
    config = {
        "net": cfg,
        "diffusion_steps": int(args.get("diffusion_steps", diffusion_steps)),
        "cache_dir": cache_dir,
        "embedder": embedder,
        "temporal_window": window,
        "tpose_row": "self",
        "max_joints": 143,
        "source": {"reference": str(src)},
    }
    with atomic_path(Path(out).expanduser()) as tmp:
        torch.save({"state_dict": {f"net.{k}": v for k, v in ours.items()}, "nmb": config}, tmp)
    return config
