"""``nmb-m2m``: the command of :mod:`nmb_lightning.evaluation.m2m`."""

from __future__ import annotations

from pathlib import Path

from ..evaluation.m2m import M2MConfig, retarget


def main(argv: list[str] | None = None) -> int:
    """``python -m nmb_lightning.commands.m2m --cache C --source Char/stem --target Char``"""
    import argparse
    import time

    from ..blending.export import features_to_motion, write_outputs
    from ..data.cache import open_cache
    from .common import run_user_task

    ap = argparse.ArgumentParser(
        prog="python -m nmb_lightning.commands.m2m", description=__doc__.split("\n")[0]
    )
    ap.add_argument("--cache", required=True, help="a dataset cache (preprocess output)")
    ap.add_argument("--source", required=True, help="the motion to transfer: Character/stem")
    ap.add_argument("--target", required=True, help="the target character (its clips: examples)")
    ap.add_argument("--out", default="outputs/m2m", help="output folder (m2m.bvh, .npy)")
    ap.add_argument("--correspondence", help='JSON {"pairs": [[target joint, source joint]]}')
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--reconstruction", default="hybrid")
    d = M2MConfig()
    for f in ("patch_size", "num_steps"):
        ap.add_argument(f"--{f.replace('_', '-')}", type=int, default=getattr(d, f))
    for f in ("coarse_ratio", "pyr_factor", "alpha", "matching_alpha", "noise_sigma"):
        ap.add_argument(f"--{f.replace('_', '-')}", type=float, default=getattr(d, f))
    ap.add_argument(
        "--channels",
        choices=("rotations", "all"),
        default=d.channels,
        help="what the source sets on corresponded joints (default: %(default)s, as released)",
    )
    a = ap.parse_args(argv)

    def task() -> int:
        cfg = M2MConfig(
            a.patch_size,
            a.coarse_ratio,
            a.pyr_factor,
            a.num_steps,
            a.alpha,
            a.matching_alpha,
            a.noise_sigma,
            a.channels,
        )
        t0 = time.perf_counter()
        cache = open_cache(Path(a.cache))
        feats, data, pairs = retarget(
            cache,
            a.source,
            a.target,
            correspondence=a.correspondence,
            cfg=cfg,
            seed=a.seed,
        )
        seconds = time.perf_counter() - t0
        clips = cache.clips[a.target]
        ft = clips[0].frame_time if clips else 1 / 30
        ex = features_to_motion(feats, data, frame_time=ft, mode=a.reconstruction)
        names = data.names
        zones = {
            "method": "m2m",
            "source": a.source,
            "target": a.target,
            "seed": a.seed,
            "pairs": [[names[t], int(s)] for t, s in pairs],
            "seconds": seconds,
            "config": vars(cfg),
        }
        files = write_outputs(Path(a.out), "m2m", ex, feats, zones)
        print(
            f"M2M {a.source} -> {a.target}: {len(feats)} frames, {len(pairs)} corresponded "
            f"joints, {seconds:.2f} s; wrote {files['bvh']}"
        )
        return 0

    return run_user_task(task)


if __name__ == "__main__":
    raise SystemExit(main())
