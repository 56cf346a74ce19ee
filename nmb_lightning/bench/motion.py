"""Motion-core throughput over the shared Truebones files: parse, FK, features, pipeline."""

from __future__ import annotations

import os
from pathlib import Path

from ..motion import Character, choose_rest_file, load_bvh, read_clip
from . import Result, rate_result, register, repeat

FULL_TRUEBONES_FRAMES = 147_178


def shared_data_dir() -> Path:
    """``$NMB_SHARED_DATA``, else ``../shared/data`` from the working directory."""
    path = Path(os.environ.get("NMB_SHARED_DATA", "../shared/data"))
    if not path.is_dir():
        raise FileNotFoundError(
            f"no real data at {path} (set NMB_SHARED_DATA to the folder holding truebones/)"
        )
    return path


def truebones_files() -> dict[str, list[Path]]:
    root = shared_data_dir() / "truebones"
    folders = {d.name: sorted(d.glob("*.bvh")) for d in sorted(root.iterdir()) if d.is_dir()}
    return {k: v for k, v in folders.items() if v}


@register("motion")
def bench_motion(repeats: int) -> list[Result]:
    folders = truebones_files()
    files = [f for fs in folders.values() for f in fs]
    motions = [read_clip(f) for f in files]
    frames = sum(m.n_frames for m in motions)
    note = f"{len(files)} files, {frames} frames, {len(folders)} characters"

    def parse():
        for f in files:
            load_bvh(f)

    def fk():
        for m in motions:
            m.global_positions()

    chars = {
        name: Character.from_rest_clip(read_clip(choose_rest_file(fs)), name)
        for name, fs in folders.items()
    }
    owners = [name for name, fs in folders.items() for _ in fs]
    pairs = [(chars[name], m) for name, m in zip(owners, motions, strict=True)]

    def features():
        for ch, m in pairs:
            ch.features(m)

    def pipeline():
        # what preprocessing does per character: read every clip once, build the rest pose
        # from the chosen rest clip, then canonicalise and extract features of every clip
        for name, fs in folders.items():
            clips = {f: read_clip(f) for f in fs}
            ch = Character.from_rest_clip(clips[choose_rest_file(fs)], name)
            for m in clips.values():
                ch.features(m)

    rows = [
        rate_result("motion", "parse", frames, "frames/s", repeat(parse, repeats), note),
        rate_result("motion", "fk", frames, "frames/s", repeat(fk, repeats)),
        rate_result(
            "motion", "canonicalise+features", frames, "frames/s", repeat(features, repeats)
        ),
    ]
    pipe = rate_result(
        "motion", "parse+canonicalise+features", frames, "frames/s", repeat(pipeline, repeats)
    )
    pipe.note = (
        f"target >= 10000 frames/s on one core; full Truebones "
        f"({FULL_TRUEBONES_FRAMES} frames) ≈ {FULL_TRUEBONES_FRAMES / pipe.median:.1f} s"
    )
    rows.append(pipe)
    return rows
