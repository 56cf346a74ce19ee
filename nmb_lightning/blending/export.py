"""Generated features → BVH (canonical or the source files' space), zones JSON, features."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..motion import Character, Motion, save_bvh
from ..motion.reconstruct import (
    Reconstruction,
    canonical_motion,
    check_mode,
    reconstruct,
    to_original_space,
)
from ..utils.fs import atomic_write_text, save_npy

SPACES = ("canonical", "original")


@dataclass
class Exported:
    motion: Motion
    reconstruction: Reconstruction
    seconds: float


def features_to_motion(
    features: np.ndarray,
    character: Character,
    *,
    frame_time: float,
    mode: str = "hybrid",
    space: str = "canonical",
    refine_steps: int = 0,
    source: str | None = None,
) -> Exported:
    """A Motion with the character's real joint names from features (T, J, 13)."""
    check_mode(mode)
    if space not in SPACES:
        raise ValueError(f"unknown space {space!r} (choose {', '.join(SPACES)})")
    t0 = time.perf_counter()
    c = character
    r = reconstruct(features, c.parents, c.offsets, mode, refine_steps)
    motion = canonical_motion(r, c.names, c.parents, c.offsets, frame_time, source)
    if space == "original":
        if c.facing is None or c.raw_offsets is None:
            raise ValueError(
                f"{c.name}: no source-file space recorded for this character (a cache older "
                "than original-space export, or an AnyTop import); re-run preprocessing"
            )
        motion = to_original_space(
            motion, c.raw_offsets, c.global_rotations, c.facing, c.scale, c.ground
        )
    return Exported(motion, r, time.perf_counter() - t0)


def write_outputs(
    out_dir: Path, stem: str, exported: Exported, features: np.ndarray, zones: dict
) -> dict[str, Path]:
    """``<stem>.bvh``, ``<stem>.npy`` (features) and ``<stem>.zones.json``, atomically."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {
        "bvh": out_dir / f"{stem}.bvh",
        "npy": out_dir / f"{stem}.npy",
        "zones": out_dir / f"{stem}.zones.json",
    }
    save_bvh(exported.motion, paths["bvh"])
    save_npy(paths["npy"], features.astype(np.float32))
    atomic_write_text(paths["zones"], json.dumps(zones, indent=1) + "\n")
    return paths
