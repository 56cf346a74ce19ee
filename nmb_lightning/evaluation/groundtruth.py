"""Retargeting and blending errors against the procedural zoo's exact ground truth.

``python -m nmb_lightning.commands.groundtruth CKPT [--steps 20] [--out FILE.json]``

For every entry of ``ground_truth/index.json`` the model retargets (DDPM) or blends (DDIM with
inversion), each output is reconstructed in every mode, and compared with the ground-truth clip
canonicalised on the same character: mean per-joint position error with the root's x/z removed
(``rr``, canonical units, mean bone = 0.209), and with the integrated trajectory kept
(``world``), the global-rotation angle error of the joints that have children (``rot``, which
tells twist apart), and the distance from the animation's joints to the generated ric positions
(``self``). ``exact`` is the floor: each mode on the ground truth's own features.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from ..blending.checkpoint import LoadedModel
from ..blending.pipeline import make_engine
from ..blending.subjects import character_data, subject_from_raw
from ..data.cache import MotionCache
from ..metrics.functional import joint_errors
from ..motion import read_clip
from ..motion.kinematics import global_rotations
from ..motion.reconstruct import MODES, reconstruct
from .m2m import CorrespondenceError, M2MSetup


def _rotation_error(local: np.ndarray, truth_local: np.ndarray, parents: np.ndarray) -> float:
    """Mean geodesic angle (degrees) between global rotations of joints that have children."""
    n = min(len(local), len(truth_local))
    g = global_rotations(local[:n], parents)
    t = global_rotations(truth_local[:n], parents)
    inner = np.zeros(len(parents), dtype=bool)
    inner[parents[1:]] = True
    rel = np.swapaxes(g[:, inner], -1, -2) @ t[:, inner]
    cos = np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1) / 2, -1, 1)
    return float(np.degrees(np.arccos(cos)).mean())


def ground_truth_index(cache: MotionCache, zoo_dir: str | Path | None = None) -> Path | None:
    """The zoo's ground-truth index for a cache built from the zoo; None for other data."""
    path = Path(zoo_dir or cache.manifest.get("raw_dir", "")) / "ground_truth" / "index.json"
    return path if path.is_file() else None


def evaluate(
    model: LoadedModel | None,
    cache: MotionCache,
    *,
    steps: int = 20,
    seed: int = 0,
    limit: int | None = None,
    zoo_dir: str | Path | None = None,
    device: str = "cpu",
    method: str = "ours",
    m2m: M2MSetup | None = None,
    options: dict | None = None,
) -> dict:
    """Every ground-truth entry through the model (``cache``: the zoo's, for the characters'
    conditions); ``method="m2m"``: the retargeting entries through Motion2Motion instead (no
    model; the target character's cached clips are its examples). ``options``: the engine's
    inference options (keywords of :func:`~..blending.make_engine`, ``spacing`` among them).
    ``m2m``: how M2M runs (:class:`~.m2m.M2MSetup`); its default examples (``motion``) put the
    target's own clip of the ground truth's action among them, ``others`` leaves it out."""
    if method not in ("ours", "m2m"):
        raise ValueError(f"unknown method {method!r} (ours, m2m)")
    index_path = ground_truth_index(cache, zoo_dir)
    if index_path is None:
        raise FileNotFoundError(
            f"{cache.root}: not a zoo cache (no ground_truth/index.json beside its raw data)"
        )
    raw = index_path.parent.parent
    index = json.loads(index_path.read_text())
    options = options or {}
    engine = make_engine(model, device, **options) if method == "ours" else None
    rows, skipped = [], []
    entries = index["entries"][:limit]
    if method == "m2m":
        entries = [e for e in entries if e["kind"] == "retarget"]
    for entry in entries:
        t0 = time.perf_counter()
        if entry["kind"] == "retarget":
            src = subject_from_raw(
                raw / entry["src_clip"], character_data(cache, entry["src_character"]), raw
            )
            ref_data = character_data(cache, entry["tgt_character"])
            ref = subject_from_raw(raw / ref_data.source, ref_data, raw)
            if engine is None:
                try:
                    feats = (m2m or M2MSetup()).run(
                        cache, ref_data, src.features, src.character, entry["src_clip"], seed
                    )
                except CorrespondenceError as exc:  # listed, not guessed
                    skipped.append({"gt": entry["gt"], "why": str(exc)})
                    continue
            else:
                feats = engine.blend(ref, src, mode="retarget", steps=steps, seed=seed).features[0]
        else:
            data = character_data(cache, entry["character"])
            ref = subject_from_raw(raw / entry["ref_clip"], data, raw)
            tgt = subject_from_raw(raw / entry["tgt_clip"], data, raw)
            res = engine.blend(ref, tgt, overlap=entry["overlap"], steps=steps, seed=seed)
            feats = res.features[0]
        c = ref.character  # results are on the reference's skeleton
        canon, truth_feats = c.process(read_clip(raw / entry["gt"]))
        truth = canon.global_positions()
        row = {
            "kind": entry["kind"],
            "gt": entry["gt"],
            "joints": ref.character.n_joints,
            "frames": len(feats),
            "seconds": time.perf_counter() - t0,
        }
        for mode in MODES:
            gen = reconstruct(feats, c.parents, c.offsets, mode)
            ex = reconstruct(truth_feats, c.parents, c.offsets, mode)
            row[mode] = {
                **joint_errors(gen.positions, truth),
                "self": gen.position_error,
                "rot": _rotation_error(gen.local_rotations, canon.rotations, c.parents),
                "exact": joint_errors(ex.positions, truth)["rr"],
                "exact_rot": _rotation_error(ex.local_rotations, canon.rotations, c.parents),
            }
        rows.append(row)
        print(_row_line(row), flush=True)
    summary = {}
    for kind in ("retarget", "blend"):
        sel = [r for r in rows if r["kind"] == kind]
        if sel:
            keys = ("rr", "world", "self", "rot", "exact", "exact_rot")
            summary[kind] = {
                m: {k: float(np.mean([r[m][k] for r in sel])) for k in keys} for m in MODES
            }
    return {
        "method": method,
        "checkpoint": str(model.path) if model is not None else None,
        "steps": steps,
        "spacing": options.get("spacing", "ddim"),
        "seed": seed,
        "rows": rows,
        "summary": summary,
        **({"skipped": skipped} if skipped else {}),
    }


def _row_line(r: dict) -> str:
    cells = "  ".join(f"{m} rr {r[m]['rr']:.3f} self {r[m]['self']:.4f}" for m in MODES)
    return f"{r['kind']:8s} {Path(r['gt']).stem[:34]:34s} J={r['joints']:2d} {cells}"


def table(result: dict) -> str:
    lines = [
        "| setting | mode | joint error vs GT, root-relative | world | rotation error vs "
        "GT (deg) | joints to generated positions | floor: joints / rotations from exact "
        "features |",
        "|---|---|---|---|---|---|---|",
    ]
    for kind, by_mode in result["summary"].items():
        for m, v in by_mode.items():
            lines.append(
                f"| {kind} | {m} | {v['rr']:.4f} | {v['world']:.4f} | {v['rot']:.1f} "
                f"| {v['self']:.4f} | {v['exact']:.1e} / {v['exact_rot']:.2f} |"
            )
    return "\n".join(lines)


def same_entries(results: dict[str, dict], mode: str = "hybrid") -> str:
    """Methods side by side on the retargeting entries every one of them served (M2M skips
    skeletons without legs), ``mode`` reconstruction."""
    rows = {
        m: {r["gt"]: r for r in res["rows"] if r["kind"] == "retarget"}
        for m, res in results.items()
    }
    common = sorted(set.intersection(*(set(r) for r in rows.values())))
    lines = [
        f"Retargeting entries served by every method ({len(common)}; {mode}):",
        "",
        "| method | joint error vs GT, root-relative | world | rotation error vs GT (deg) "
        "| seconds per clip (median) |",
        "|---|---|---|---|---|",
    ]
    for m, by_gt in rows.items():
        sel = [by_gt[g] for g in common]
        if not sel:
            continue
        v = {k: float(np.mean([r[mode][k] for r in sel])) for k in ("rr", "world", "rot")}
        secs = float(np.median([r["seconds"] for r in sel]))
        lines.append(f"| {m} | {v['rr']:.4f} | {v['world']:.4f} | {v['rot']:.1f} | {secs:.2f} |")
    return "\n".join(lines)


def markdown(results: list[dict]) -> str:
    """A report of one or more runs (e.g. 100 and 20 steps) for ``reports/``."""
    out = [
        "# Blending and retargeting against the zoo's ground truth",
        "",
        "Generated by `python -m nmb_lightning.commands.groundtruth CKPT --steps N --out "
        "F.json` and rendered with `--render F.json ... --markdown` (this file). Errors are "
        "in canonical units (mean bone length 0.209); `rr` removes the root's x/z per frame; "
        "rotation errors are geodesic angles of the global rotations of joints with children.",
        "",
    ]
    for res in results:
        secs = [r["seconds"] for r in res["rows"]]
        spacing = "" if res["steps"] == 100 else f", {res.get('spacing', 'even')} spacing"
        made = f" Code {res['git']}; command `{res['command']}`." if res.get("git") else ""
        out += [
            f"## {res['steps']} diffusion steps{spacing}",
            "",
            f"Checkpoint `{res['checkpoint']}`, seed {res['seed']}, {len(res['rows'])} "
            f"ground-truth clips, median {float(np.median(secs)):.1f} s per clip "
            f"(inversion + sampling + three reconstructions, 2-core CPU).{made}",
            "",
            table(res),
            "",
            "| clip | joints | frames | positions_ik rr | rotations rr | "
            "hybrid rr | hybrid rotation (deg) |",
            "|---|---|---|---|---|---|---|",
        ]
        for r in res["rows"]:
            out.append(
                f"| {Path(r['gt']).stem} | {r['joints']} | {r['frames']} | "
                f"{r['positions_ik']['rr']:.3f} | {r['rotations']['rr']:.3f} | "
                f"{r['hybrid']['rr']:.3f} | {r['hybrid']['rot']:.1f} |"
            )
        out.append("")
    return "\n".join(out)
