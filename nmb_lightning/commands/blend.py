"""``python -m nmb_lightning.blend ckpt_path=... ref=... tgt=...``: blend two motions (same or
different skeletons) or retarget one, into a BVH that opens in Blender, with a GIF."""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from .common import CONFIG_DIR, run_user_task


def blend(cfg: DictConfig) -> dict:
    from ..utils.fs import folder_lock

    with folder_lock(cfg.out_dir):  # a second blend into this folder stops here, in one line
        return _blend(cfg)


def _blend(cfg: DictConfig) -> dict:
    from ..blending import Schedule, blend_clips, load_checkpoint, make_engine, summary_lines
    from ..blending.pipeline import engine_options

    sched = Schedule(**OmegaConf.to_container(cfg.schedule, resolve=True))
    model = load_checkpoint(cfg.ckpt_path, cfg.device)
    faces = list(cfg.face_joints) if cfg.face_joints else None
    engine = make_engine(model, cfg.device, **engine_options(cfg))
    if cfg.get("progress"):  # machine-readable lines for front ends (the Blender add-on)
        engine.progress = lambda stage, k, n: print(f"progress {stage} {k}/{n}", flush=True)
    out = blend_clips(
        model,
        str(cfg.ref),
        str(cfg.tgt),
        cfg.out_dir,
        overlap=int(cfg.overlap),
        schedule=sched,
        mode=cfg.mode,
        sampler=cfg.sampler,
        steps=int(cfg.steps),
        inversion=bool(cfg.inversion),
        seed=int(cfg.seed),
        repetitions=int(cfg.repetitions),
        reconstruction=cfg.reconstruction,
        refine_steps=int(cfg.refine_steps),
        space=cfg.space,
        face_joints=faces,
        gif=bool(cfg.gif),
        mp4=bool(cfg.mp4),
        device=cfg.device,
        cache_dir=cfg.get("cache_dir"),
        names_dir=Path(cfg.paths.data_dir) / "cache" / "adhoc",
        ref_range=_range(cfg.ref_range),
        tgt_range=_range(cfg.tgt_range),
        engine=engine,
    )
    print("\n".join(summary_lines(out)))
    return out.timings


def _range(value) -> list[int] | None:
    return None if value is None else [int(v) for v in value]


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="blend")
def main(cfg: DictConfig) -> None:
    code = run_user_task(lambda: blend(cfg) and 0, debug=bool(cfg.get("debug_errors")))
    if code:
        sys.exit(code)


if __name__ == "__main__":
    main()
