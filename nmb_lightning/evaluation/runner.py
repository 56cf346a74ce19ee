"""The evaluation protocol on a loaded model: the one path of the evaluate command, training's
``evaluate=`` and the learning curve (spec F).

Generates (or reads) the benchmark pairs, runs every method of each setting (in-skeleton:
ours, AnyTop, NLA crossfades; cross-skeleton: ours DDIM and DDPM; retargeting: ours DDPM),
writes ``metrics.json``/``.md`` and the pair lists; :func:`flat_metrics` gives
``eval/<setting>/<method>/<metric>`` for sweeps.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from omegaconf import DictConfig, OmegaConf

from ..utils.config import CONFIG_DIR

if TYPE_CHECKING:
    from ..blending import LoadedModel


def evaluate(cfg: DictConfig) -> dict:
    """The protocol on ``cfg.ckpt_path`` (the CLI's task): load the model, then
    :func:`evaluate_model`."""
    from ..blending import load_checkpoint

    for s in cfg.settings:  # before any loading: a typo costs nothing
        check_setting(s)
    return evaluate_model(load_checkpoint(cfg.ckpt_path, cfg.device), cfg)


def check_setting(s: str) -> None:
    from . import SETTINGS

    if s not in SETTINGS:
        raise ValueError(f"unknown setting {s!r} (choose {', '.join(SETTINGS)})")


def batch_size_for(value, device: str) -> int:
    """``auto``: one pair per denoising call on a CPU, 8 on a GPU. Measured on the 2-core VM
    (``python -m nmb_lightning.bench evaluate``), batching pairs is slower there: the padding
    to the longest clip costs more than the calls it saves."""
    if str(value) == "auto":
        return 1 if device == "cpu" else 8
    return int(value)


def m2m_setup(cfg: DictConfig):
    """``cfg.m2m`` (examples, channels, root) as the typed setup M2M runs with."""
    from .m2m import M2MSetup

    given = OmegaConf.to_container(cfg.m2m, resolve=True) if cfg.get("m2m") else {}
    unknown = sorted(set(given) - {"examples", "channels", "root"})
    if unknown:
        raise ValueError(f"m2m: unknown option(s) {', '.join(unknown)} (examples, channels, root)")
    return M2MSetup(**given)


def evaluate_model(model: LoadedModel, cfg: DictConfig) -> dict:
    """The one evaluation path (the CLI, training's ``evaluate=``): every setting and method
    of ``cfg`` on a loaded model, on ``cfg.cache_dir`` or its training cache, on
    ``cfg.device``; writes ``metrics.json``/``.md`` (and the frames reports draw) into
    ``cfg.out_dir``."""
    from ..blending import Schedule, load_checkpoint, make_engine
    from ..blending.pipeline import engine_options
    from ..utils.fs import atomic_write_text, save_npz
    from ..utils.runs import provenance
    from . import (
        METHODS,
        EvalConfig,
        Evaluator,
        evaluate_pairs,
        make_pairs,
        read_pairs,
        write_pairs,
    )
    from .protocol import STRIP_FILE

    started = provenance("nmb_lightning.evaluate")  # the code it starts on, not ends on

    for s in cfg.settings:
        check_setting(s)
    spacing = cfg.get("spacing", "ddim")
    cache = model.open_cache(cfg.cache_dir, required=True)
    anytop = None
    if cfg.anytop_ckpt:
        anytop = make_engine(load_checkpoint(cfg.anytop_ckpt, cfg.device), cfg.device, spacing)
    ecfg = EvalConfig(
        steps=int(cfg.steps),
        overlap=int(cfg.overlap),
        schedule=Schedule(**OmegaConf.to_container(cfg.schedule, resolve=True)),
        repetitions=int(cfg.repetitions),
        pool_cap=int(cfg.pool_cap),
        seed=int(cfg.seed),
        reconstruction=cfg.reconstruction,
        metric_source=cfg.metric_source,
        batch_size=batch_size_for(cfg.get("batch_size", "auto"), str(cfg.device)),
        reuse_inversions=bool(cfg.get("reuse_inversions", True)),
        m2m=m2m_setup(cfg),
    )
    fid = None
    if cfg.get("fid_ckpt"):
        fid = make_engine(load_checkpoint(cfg.fid_ckpt, cfg.device), cfg.device)
    options = engine_options(cfg)  # the inference options, for the pairs and the ground truth
    ours = make_engine(model, cfg.device, **options)
    ev = Evaluator(ours, cache, ecfg, anytop, fid)
    out = Path(cfg.out_dir)
    p = cfg.pairs
    lists = {}
    needed = {"in_skel" if s == "in_skel" else "x_skel" for s in cfg.settings}
    for kind in sorted(needed):  # a pairs dir need only hold the lists its settings read
        if p.dir:
            lists[kind] = read_pairs(Path(p.dir) / kind)
        else:
            lists[kind] = make_pairs(
                cache, kind, p.category, int(p.n_per_skel), int(p.min_length), int(p.seed)
            )
        if p.limit:
            lists[kind] = lists[kind][: int(p.limit)]
        write_pairs(out / "pairs" / kind, lists[kind])
    results = []

    def progress(setting, method, k, n, rec):
        print(
            f"  {setting:8s} {method:15s} {k}/{n}  {rec['ref']} -> {rec['tgt']}  "
            f"{rec['seconds']:.1f} s",
            flush=True,
        )

    studied = bool(cfg.get("fid_study")) and "in_skel" in cfg.settings  # why FID ranks so
    strip: dict = {}  # the first model output's frames: what reports draw, without the model
    made: dict = {}  # the in-skeleton codes, which the FID study reads again
    for setting in cfg.settings:
        pairs = lists["in_skel" if setting == "in_skel" else "x_skel"]
        methods = [m for m in METHODS[setting] if cfg.methods is None or m in cfg.methods]
        if anytop is None:
            methods = [m for m in methods if m != "anytop"]
        keep = made if studied and setting == "in_skel" else None
        for method in methods:
            first = None if strip else strip  # filled by the first method that blends
            results.append(evaluate_pairs(ev, setting, method, pairs, progress, keep, first))
    study = None
    if studied:
        from .fid_study import fid_study

        study = fid_study(ev, lists["in_skel"], made=made)
    if strip:
        save_npz(out / STRIP_FILE, **strip, steps=np.asarray(int(cfg.steps)))
    record = {
        **started,
        "checkpoint": str(model.path),
        "anytop_checkpoint": cfg.anytop_ckpt,
        "fid_checkpoint": str(cfg.get("fid_ckpt") or model.path),
        "cache": str(cache.root),
        "config": OmegaConf.to_container(cfg, resolve=True),
        "results": results,
    }
    if study is not None:
        record["fid_study"] = study
    if cfg.probes:
        from .probes import latent_probes

        record["probes"] = latent_probes(ev.engine, cache, out / "latent_tsne.png")
    from . import groundtruth

    if cfg.groundtruth and groundtruth.ground_truth_index(cache):  # the zoo: exact references
        record["groundtruth"] = groundtruth.evaluate(
            model,
            cache,
            steps=int(cfg.steps),
            seed=int(cfg.seed),
            limit=cfg.pairs.limit,
            device=cfg.device,
            options=options,
        )
        if "retarget" in cfg.settings and (cfg.methods is None or "m2m" in cfg.methods):
            record["groundtruth_m2m"] = groundtruth.evaluate(
                None,
                cache,
                seed=int(cfg.seed),
                limit=cfg.pairs.limit,
                method="m2m",
                m2m=ecfg.m2m,
            )
    table = render(record)
    atomic_write_text(out / "metrics.json", json.dumps(record, indent=1) + "\n")
    atomic_write_text(out / "metrics.md", table + "\n")
    print(table)
    print(f"\nwrote {out / 'metrics.json'}")
    return record


def render(record: dict) -> str:
    """An evaluation record's tables (its ``metrics.md``): the paper's tables, the latent
    probes, and on the zoo the ground-truth errors (M2M's beside ours on the entries both
    serve). ``python -m nmb_lightning.report --evaluation <run dir>`` writes it again."""
    from . import format_table, groundtruth

    text = format_table(record["results"])
    if record.get("probes"):
        text += "\n\n" + format_probes(record["probes"])
    if "groundtruth" in record:
        text += "\n\nZoo ground truth (canonical units):\n" + groundtruth.table(
            record["groundtruth"]
        )
    if "fid_study" in record:
        from .fid_study import table as study_table

        text += "\n\n" + study_table(record["fid_study"])
    if "groundtruth_m2m" in record:
        text += "\n\nZoo ground truth, M2M (retargeting):\n" + groundtruth.table(
            record["groundtruth_m2m"]
        )
        if "groundtruth" in record:
            text += "\n\n" + groundtruth.same_entries(
                {"ours": record["groundtruth"], "m2m": record["groundtruth_m2m"]}
            )
    return text


def evaluation_config(options: DictConfig | dict | None = None, **values) -> DictConfig:
    """conf/evaluate.yaml with ``options`` (e.g. a training run's ``evaluate=``) and
    ``values`` merged over it, for callers that are not the evaluate CLI."""
    base = OmegaConf.load(Path(CONFIG_DIR) / "evaluate.yaml")
    for key in ("defaults", "hydra"):
        base.pop(key, None)
    return OmegaConf.merge(base, options or {}, values)


def format_probes(p: dict) -> str:
    lines = [
        "| probe | classes | chance | F1 k=1 | k=5 | k=15 | k=30 |",
        "|---|---|---|---|---|---|---|",
    ]
    for task in ("group", "action"):
        r = p[task]
        lines.append(
            f"| {task} | {r['classes']} | {r['chance']:.2f} | {r['k1']:.2f} | "
            f"{r['k5']:.2f} | {r['k15']:.2f} | {r['k30']:.2f} |"
        )
    return "\n".join(lines)


def flat_metrics(record: dict) -> dict[str, float]:
    """``eval/<setting>/<method>/<metric>`` -> mean: what sweeps optimise and report; on the zoo
    also ``eval/groundtruth/<blend|retarget>/rr`` (root-relative joint error against the exact
    references, in the record's reconstruction mode)."""
    flat = {
        f"eval/{r['setting']}/{r['method']}/{name}": m["mean"]
        for r in record["results"]
        for name, m in r["metrics"].items()
    }
    mode = record.get("config", {}).get("reconstruction", "hybrid")
    for kind, modes in record.get("groundtruth", {}).get("summary", {}).items():
        if mode in modes:
            flat[f"eval/groundtruth/{kind}/rr"] = modes[mode]["rr"]
    return flat
