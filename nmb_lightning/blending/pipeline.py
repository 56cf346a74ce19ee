"""One call from a checkpoint and two clip references to files on disk (used by the CLI, the
benchmark and the tests)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from ..motion import positions_from_features
from .checkpoint import LoadedModel
from .engine import BlendEngine, BlendResult
from .export import Exported, features_to_motion, write_outputs
from .schedules import Schedule
from .subjects import Subject, crop, load_subject


@dataclass
class BlendOutputs:
    ref: Subject
    tgt: Subject
    result: BlendResult
    exported: list[Exported]
    files: list[dict[str, Path]]
    timings: dict[str, float] = field(default_factory=dict)
    gif: Path | None = None

    @property
    def pure_ref_errors(self) -> dict[str, float] | None:
        """Mean joint distance between the blend's pure-reference zone and the reference
        (canonical units) for in-skeleton blends, how well inversion reconstructs the input:
        ``rr`` with each frame's root x/z removed, ``world`` with the integrated trajectory."""
        if self.result.timeline.mode != "in_skel":
            return None
        s = self.result.timeline.transition[0]
        if s == 0:
            return None
        from ..metrics.functional import joint_errors

        return joint_errors(
            self.exported[0].reconstruction.positions[:s],
            positions_from_features(self.ref.features)[:s],
        )


# the engine's inference options a blend/evaluate config may set, with their types
ENGINE_OPTIONS = {
    "spacing": str,
    "invert_from": int,
    "keep_input": bool,
    "feather": int,
    "noise_scale": float,
    "from_crossfade": float,
}


def engine_options(cfg) -> dict:
    """The :data:`ENGINE_OPTIONS` a config (any mapping) sets, typed: keywords of
    :func:`make_engine`; options it does not set keep the engine's defaults."""
    return {k: cast(cfg[k]) for k, cast in ENGINE_OPTIONS.items() if cfg.get(k) is not None}


def make_engine(
    model: LoadedModel,
    device: str = "cpu",
    spacing: str = "ddim",
    invert_from: int = 0,
    keep_input: bool = False,
    feather: int = 0,
    noise_scale: float = 1.0,
    from_crossfade: float = 0.0,
) -> BlendEngine:
    """The engine of a loaded model; ``invert_from`` / ``keep_input`` / ``feather`` /
    ``noise_scale`` / ``from_crossfade``: see :class:`BlendEngine`."""
    c = model.config
    return BlendEngine(
        model.net,
        diffusion_steps=c.diffusion_steps,
        temporal_window=c.temporal_window,
        tpose_row=c.tpose_row,
        max_joints=c.max_joints,
        device=device,
        spacing=spacing,
        invert_from=invert_from,
        keep_input=keep_input,
        feather=feather,
        noise_scale=noise_scale,
        from_crossfade=from_crossfade,
    )


def load_subjects(
    model: LoadedModel,
    specs: list[str],
    *,
    cache_dir: str | Path | None = None,
    names_dir: str | Path | None = None,
    face_joints: list[str] | None = None,
) -> list[Subject]:
    """Clip references resolved for this model: cached clips need its dataset cache
    (``cache_dir`` or where training left it); BVH files need only the checkpoint, whose
    trained characters keep their training normalisation."""
    # BVH files alone need no cache: a shipped zoo model then does not build its zoo
    files_only = all(Path(s).suffix.lower() == ".bvh" for s in specs)
    cache = model.open_cache(cache_dir, zoo=not files_only)
    trained = model.config.characters or (cache.characters if cache is not None else {})
    if names_dir is None:  # BVH files' name embeddings: beside the data, else the outputs
        data = Path(model.config.data_dir) if model.config.data_dir else None
        names_dir = (
            (data if data is not None and data.is_dir() else Path("outputs")) / "cache" / "adhoc"
        )
    return [
        load_subject(
            s,
            cache,
            names_dir=Path(names_dir),
            trained=trained,
            face_joints=face_joints,
            embedder=model.config.embedder,
        )
        for s in specs
    ]


def blend_clips(
    model: LoadedModel,
    ref: str | Subject,
    tgt: str | Subject,
    out_dir: str | Path,
    *,
    overlap: int = 30,
    schedule: Schedule | None = None,
    mode: str | None = None,
    sampler: str | None = None,
    steps: int = 100,
    inversion: bool = True,
    seed: int = 0,
    repetitions: int = 1,
    reconstruction: str = "hybrid",
    refine_steps: int = 0,
    space: str = "canonical",
    face_joints: list[str] | None = None,
    gif: bool = True,
    mp4: bool = False,
    names_dir: str | Path | None = None,
    cache_dir: str | Path | None = None,
    device: str = "cpu",
    ref_range: list[int] | None = None,
    tgt_range: list[int] | None = None,
    engine: BlendEngine | None = None,
) -> BlendOutputs:
    """Blend (or retarget) and write ``blend[_rK].bvh/.npy/.zones.json`` and ``blend.gif``."""
    out_dir = Path(out_dir)
    t_all = time.perf_counter()
    t0 = time.perf_counter()
    specs = [s for s in (ref, tgt) if isinstance(s, str)]
    if specs:
        loaded = iter(
            load_subjects(
                model,
                specs,
                cache_dir=cache_dir,
                names_dir=names_dir,
                face_joints=face_joints,
            )
        )
        ref = next(loaded) if isinstance(ref, str) else ref
        tgt = next(loaded) if isinstance(tgt, str) else tgt
    t_load = time.perf_counter() - t0
    ref, tgt = crop(ref, ref_range), crop(tgt, tgt_range)
    engine = engine or make_engine(model, device)
    result = engine.blend(
        ref,
        tgt,
        overlap=overlap,
        schedule=schedule,
        mode=mode,
        sampler=sampler,
        steps=steps,
        repetitions=repetitions,
        seed=seed,
        inversion=inversion,
    )
    t0 = time.perf_counter()
    zones = {
        **result.timeline.zones(),
        "ref_clip": ref.source,
        "tgt_clip": tgt.source,
        "joints": list(ref.character.names),
        "sampler": result.sampler,
        "steps": result.steps,
        "seed": result.seed,
        "reconstruction": reconstruction,
        "space": space,
        "schedule": vars(schedule or Schedule()),
        "alpha": [round(float(a), 6) for a in result.alpha],  # the target's weight per frame
    }
    exported, files = [], []
    n_rep = len(result.features)
    for k in range(n_rep):
        ex = features_to_motion(
            result.features[k],
            ref.character,
            frame_time=ref.frame_time,
            mode=reconstruction,
            space=space,
            refine_steps=refine_steps,
            source=str(out_dir / "blend.bvh"),
        )
        stem = "blend" if n_rep == 1 else f"blend_r{k}"
        files.append(
            write_outputs(out_dir, stem, ex, result.features[k], {**zones, "repetition": k})
        )
        exported.append(ex)
    t_export = time.perf_counter() - t0
    out = BlendOutputs(ref, tgt, result, exported, files)
    if gif:
        t0 = time.perf_counter()
        out.gif = _write_gif(out, out_dir / "blend.gif", mp4)
        out.timings["render"] = time.perf_counter() - t0
    out.timings = {
        "load": t_load,
        **result.timings,
        "export": t_export,
        **out.timings,
        "total": time.perf_counter() - t_all,
    }
    return out


def _write_gif(out: BlendOutputs, path: Path, mp4: bool) -> Path:
    from ..viz import Panel, save_animation

    tl = out.result.timeline
    blend = Panel(
        out.exported[0].reconstruction.positions,
        out.ref.character.parents,
        "retarget" if tl.mode == "retarget" else "blend",
        tl.transition if tl.mode != "retarget" else None,
    )
    tgt_pos = positions_from_features(out.tgt.features)
    panels = [blend, Panel(tgt_pos, out.tgt.character.parents, "target")]
    if tl.mode != "retarget":
        panels.insert(
            0,
            Panel(
                positions_from_features(out.ref.features), out.ref.character.parents, "reference"
            ),
        )
    fps = 1.0 / out.ref.frame_time if out.ref.frame_time > 0 else 30.0
    return save_animation(panels, path, fps=fps, size=240, stride=2, mp4=mp4)[0]


def summary_lines(out: BlendOutputs) -> list[str]:
    r = out.result
    tl = r.timeline
    lines = [
        f"mode {tl.mode}, sampler {r.sampler}, {r.steps} steps, seed {r.seed}, "
        f"{len(r.features)} repetition(s)",
        f"reference {out.ref.source} ({out.ref.n_frames} frames, "
        f"{out.ref.character.n_joints} joints on {out.ref.character.name})",
        f"target    {out.tgt.source} ({out.tgt.n_frames} frames, "
        f"{out.tgt.character.n_joints} joints on {out.tgt.character.name})",
        f"output    {tl.n_out} frames; transition frames {tl.transition[0]}-{tl.transition[1]}",
    ]
    err = out.pure_ref_errors
    if err is not None:
        lines.append(
            f"pure-reference zone vs reference: mean joint error {err['rr']:.4f} "
            f"root-relative, {err['world']:.4f} with the trajectory"
        )
    lines.append(
        "reconstruction: mean joint distance to the generated positions "
        f"{out.exported[0].reconstruction.position_error:.4f}"
    )
    lines.append("timings (s): " + ", ".join(f"{k} {v:.2f}" for k, v in out.timings.items()))
    for f in out.files:
        lines.append(f"wrote {f['bvh']}  (+ .npy, .zones.json)")
    if out.gif:
        lines.append(f"wrote {out.gif}")
    return lines
