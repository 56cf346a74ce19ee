"""Why a checkpoint's blends jitter: the figures that explain it, per checkpoint.

For in-skeleton pairs blended with DDIM inversion (the paper's setting):

- ``t0_error``: RMS of x̂0 − x0 when the model denoises a clean clip at t = 0 (normalised
  units). The first inversion step divides it by √(1 − ᾱ₀), so a model that is inexact here
  inverts to noise far from N(0, 1);
- ``t0_error_zero_input``: the same with the decoder's input x_t zeroed (only the semantic code
  and the skeleton left). Close to ``t0_error``: the decoder rebuilds the clip from its code and
  does not yet copy its nearly clean input, the regime of an under-trained model;
- ``noise_std``: the standard deviation of the DDIM-inverted noise of the inputs (1 for an
  exact model and Gaussian data);
- ``pure_ref_error``: mean root-relative joint error of the blend's pure-reference zone against
  the reference (canonical units): how well inversion + sampling give the input back;
- ``jitter``: RMS second difference of root-relative joint positions per frame (canonical
  units) of the output's transition, and ``jitter_ratio`` = that over the same figure of the
  two input clips (1: as smooth as real motion);
- ``jerk_ratio``: jerk (mean ‖Δ³‖ of root-relative positions) of the output's transition over
  the mean jerk of the two whole input clips: the paper's Jerk ratio against the inputs
  themselves rather than the character's other clips (1: as smooth as the inputs);
- ``pure_jerk_ratio``: jerk (mean ‖Δ³‖ of root-relative positions) of the output's two pure
  zones over the same frames of the inputs, averaged: whether the round trip (invert, then
  sample) itself shakes (1: the input's own motion);
- ``seam_ratio``: the larger of the two steps where the transition meets the pure zones
  (‖p(t) − p(t−1)‖ of root-relative positions at the transition's first frame and at the frame
  after its last) over the inputs' median frame step: a pop a viewer sees at a seam (1: a
  step like any of the input's). The paper's jerk window, the transition itself, leaves both
  seams out.

``python -m nmb_lightning.commands.diagnostics CKPT [CKPT ...] [--steps 20] [--pairs 8]``
prints one row per checkpoint (a learning curve when given a run's step checkpoints).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from ..blending.engine import BlendEngine
from ..blending.subjects import Subject, cached_subject
from ..data.cache import MotionCache
from ..metrics.functional import jerk
from ..motion import positions_from_features

FIELDS = (
    "t0_error",
    "t0_error_zero_input",
    "noise_std",
    "pure_ref_error",
    "jitter",
    "jitter_ratio",
    "jerk_ratio",
    "pure_jerk_ratio",
    "seam_ratio",
)


def jitter(positions: np.ndarray) -> float:
    """RMS over frames and joints of ‖p(t+1) − 2p(t) + p(t−1)‖, root-relative (T, J, 3)."""
    p = positions - positions[:, :1]
    if len(p) < 3:
        return float("nan")
    acc = p[2:] - 2 * p[1:-1] + p[:-2]
    return float(np.sqrt((np.linalg.norm(acc, axis=-1) ** 2).mean()))


@torch.no_grad()
def t0_error(engine: BlendEngine, subjects: list[Subject], zero_input: bool = False) -> float:
    """RMS of x̂0(x0, t = 0) − x0 over the real entries of these clips (``zero_input``: the
    decoder sees zeros instead of x0; the encoder still sees the clip)."""
    batch = engine.batch([s.sample() for s in subjects])
    z = engine.encode(batch)
    t = torch.zeros(len(batch), dtype=torch.long, device=batch.motion.device)
    x_t = torch.zeros_like(batch.motion) if zero_input else batch.motion
    pred = engine.net(x_t, t, batch.condition(), z)
    real = (batch.frame_mask[:, :, None] & batch.joint_mask[:, None, :])[..., None]
    err = ((pred - batch.motion) ** 2 * real).sum() / (real.sum() * pred.shape[-1])
    return float(err.sqrt())


def diagnose_pair(engine: BlendEngine, ref: Subject, tgt: Subject, steps: int, seed: int) -> dict:
    res = engine.blend(ref, tgt, overlap=30, steps=steps, seed=seed, mode="in_skel")
    return blend_figures(engine, res, ref, tgt)


def blend_figures(engine: BlendEngine, res, ref: Subject, tgt: Subject) -> dict:
    """The figures of one made in-skeleton blend ``res`` of ``ref`` into ``tgt``."""
    s, e = res.timeline.transition
    out = positions_from_features(res.features[0])
    ref_pos = positions_from_features(ref.features)
    rr = out[:s] - out[:s, :1] * np.array([1.0, 0.0, 1.0])
    rr_ref = ref_pos[:s] - ref_pos[:s, :1] * np.array([1.0, 0.0, 1.0])
    real = np.mean([jitter(positions_from_features(x.features)) for x in (ref, tgt)])
    shake = jitter(out[max(s - 1, 0) : e + 1])  # the transition, one frame either side
    tgt_pos = positions_from_features(tgt.features)
    zones = [(out[:s], ref_pos[:s]), (out[e:], tgt_pos[e - res.timeline.tgt_s :])]
    pure = []
    for o, x in zones:
        real_jerk = _rr_jerk(x) if len(o) >= 4 else 0.0
        if real_jerk > 0:
            pure.append(_rr_jerk(o) / real_jerk)
    return {
        "t0_error": t0_error(engine, [ref, tgt]),
        "t0_error_zero_input": t0_error(engine, [ref, tgt], zero_input=True),
        "noise_std": float(np.std(np.concatenate([v.ravel() for v in res.inverted.values()]))),
        "pure_ref_error": float(np.linalg.norm(rr - rr_ref, axis=-1).mean()) if s else np.nan,
        "jitter": shake,
        "jitter_ratio": shake / real if real > 0 else float("nan"),
        "jerk_ratio": transition_jerk_ratio(out, [ref_pos, tgt_pos], s, e),
        "pure_jerk_ratio": float(np.mean(pure)) if pure else float("nan"),
        "seam_ratio": seam_ratio(out, [ref_pos, tgt_pos], s, e),
    }


def seam_ratio(out: np.ndarray, inputs: list[np.ndarray], s: int, e: int) -> float:
    """Largest step at the seams s−1→s and e−1→e of ``out`` (T, J, 3) over the median
    frame step of ``inputs``; all root-relative."""

    def steps(p: np.ndarray) -> np.ndarray:
        rr = (p - p[:, :1]).reshape(len(p), -1)
        return np.linalg.norm(np.diff(rr, axis=0), axis=-1)

    typical = float(np.median(np.concatenate([steps(x) for x in inputs])))
    d = steps(out)
    jumps = [d[k - 1] for k in (s, e) if 1 <= k <= len(d)]
    return float(max(jumps) / typical) if jumps and typical > 0 else float("nan")


def transition_jerk_ratio(out: np.ndarray, inputs: list[np.ndarray], s: int, e: int) -> float:
    """Jerk of ``out``'s transition [s, e) over the mean jerk of the whole ``inputs``, all
    root-relative (T, J, 3); NaN under 4 transition frames or for still inputs."""
    own = float(np.mean([_rr_jerk(x) for x in inputs]))
    return _rr_jerk(out[s:e]) / own if own > 0 and e - s >= 4 else float("nan")


def _rr_jerk(positions: np.ndarray) -> float:
    return jerk((positions - positions[:, :1]).reshape(len(positions), -1))


def diagnose(
    engine: BlendEngine,
    cache: MotionCache,
    pairs: list[tuple[str, str]],
    steps: int = 20,
    seed: int = 0,
) -> dict:
    """The mean of each figure over the pairs, and the per-pair values."""
    rows = []
    for k, (r, t) in enumerate(pairs):
        subs = [cached_subject(cache, *spec.split("/", 1), source=spec) for spec in (r, t)]
        rows.append({"ref": r, "tgt": t, **diagnose_pair(engine, *subs, steps, seed + k)})
    mean = {f: float(np.nanmean([row[f] for row in rows])) for f in FIELDS}
    return {"steps": steps, "pairs": len(rows), **mean, "per_pair": rows}


def diagnose_checkpoint(
    ckpt: Path,
    steps: int = 20,
    n_pairs: int = 8,
    cache_dir: str | None = None,
    seed: int = 0,
    **options,
) -> dict:
    """:func:`diagnose` on a checkpoint's first ``n_pairs`` in-skeleton walk→run pairs, with
    the engine's inference ``options`` (keywords of :func:`~..blending.make_engine`)."""
    from ..blending import load_checkpoint, make_engine
    from .pairs import make_pairs

    model = load_checkpoint(ckpt)
    cache = model.open_cache(cache_dir, required=True)
    pairs = make_pairs(cache, "in_skel", "walk_run")[:n_pairs]
    if not pairs:
        raise ValueError(f"{cache.root}: no in-skeleton walk→run pairs")
    engine = make_engine(model, **options)
    return diagnose(engine, cache, pairs, steps, seed)


def parse_clip_spec(spec: str) -> tuple[str, list[int] | None]:
    """``path.bvh`` or ``path.bvh@start:stop`` (feature frames [start, stop))."""
    path, _, rng = spec.partition("@")
    if not rng:
        return path, None
    try:
        start, stop = (int(v) for v in rng.split(":"))
    except ValueError:
        raise ValueError(f"{spec}: a frame range is @start:stop, e.g. @0:120") from None
    return path, [start, stop]


def diagnose_files(
    ckpt: str,
    pairs: list[tuple[str, str]],
    out_dir: Path,
    steps: int = 20,
    seed: int = 0,
    **options,
) -> dict:
    """:func:`blend_figures` of in-skeleton blends of BVH files (``path[@start:stop]`` specs;
    the clips users bring, e.g. characters the model never saw), each blend's GIF and BVH
    written to ``out_dir/<k>_<ref>__<tgt>/``."""
    from ..blending import blend_clips, load_checkpoint, make_engine

    model = load_checkpoint(ckpt)
    engine = make_engine(model, **options)
    rows = []
    for k, (r, t) in enumerate(pairs):
        (rp, rr), (tp, tr) = parse_clip_spec(r), parse_clip_spec(t)
        name = f"{k}_{Path(rp).stem}__{Path(tp).stem}"
        made = blend_clips(
            model,
            rp,
            tp,
            Path(out_dir) / name,
            steps=steps,
            seed=seed + k,
            ref_range=rr,
            tgt_range=tr,
            mode="in_skel",
            engine=engine,
        )
        figures = blend_figures(engine, made.result, made.ref, made.tgt)
        rows.append({"ref": r, "tgt": t, "folder": name, **figures})
    mean = {f: float(np.nanmean([row[f] for row in rows])) for f in FIELDS}
    return {"steps": steps, "pairs": len(rows), **mean, "per_pair": rows}


def render(record: dict) -> str:
    """The table of a ``--out`` record (``python -m nmb_lightning.report --diagnostics``),
    checkpoints named by their run folder's last parts."""
    named = [("/".join(Path(k).parts[-4:]), v) for k, v in record.items() if not k.startswith("_")]
    return format_rows(named)


def format_rows(named: list[tuple[str, dict]]) -> str:
    lines = [
        "| checkpoint | pairs | t=0 error | t=0 error, input zeroed | inverted noise std | "
        "pure-ref error | jitter | jitter ratio | transition jerk ratio | pure-zone jerk ratio | "
        "seam ratio |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, d in named:
        # fields absent from records written before they existed: "–"
        zeroed, pure = d.get("t0_error_zero_input"), d.get("pure_jerk_ratio")
        seam, jr = d.get("seam_ratio"), d.get("jerk_ratio")
        lines.append(
            f"| {name} | {d['pairs']} | {d['t0_error']:.3f} | "
            f"{'–' if zeroed is None else f'{zeroed:.3f}'} | {d['noise_std']:.2f} | "
            f"{d['pure_ref_error']:.3f} | {d['jitter']:.4f} | {d['jitter_ratio']:.1f} | "
            f"{'–' if jr is None else f'{jr:.1f}'} | "
            f"{'–' if pure is None else f'{pure:.1f}'} | "
            f"{'–' if seam is None else f'{seam:.1f}'} |"
        )
    return "\n".join(lines)
