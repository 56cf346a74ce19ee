"""Generated features → BVH (canonical or the source files' space), zones JSON, features."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..motion import Motion, save_bvh
from ..motion.reconstruct import (
    Reconstruction,
    canonical_motion,
    check_mode,
    reconstruct,
    to_original_space,
)
from ..utils.fs import atomic_write_text
from .subjects import CharacterConditions

SPACES = ("canonical", "original")


@dataclass
class Exported:
    motion: Motion
    reconstruction: Reconstruction
    seconds: float


def features_to_motion(
    features: np.ndarray,
    character: CharacterConditions,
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
    rec = character.record
    a = rec.arrays
    r = reconstruct(features, a["parents"], a["offsets"], mode, refine_steps)
    motion = canonical_motion(r, rec.joint_names, a["parents"], a["offsets"], frame_time, source)
    if space == "original":
        if "facing" not in a:
            raise ValueError(
                f"{character.name}: the cache predates original-space export (re-run preprocessing)"
            )
        motion = to_original_space(
            motion, a["raw_offsets"], a["rest_rotations"], a["facing"], rec.scale, rec.ground
        )
    return Exported(motion, r, time.perf_counter() - t0)


def write_outputs(
    out_dir: Path, stem: str, exported: Exported, features: np.ndarray, zones: dict
) -> dict[str, Path]:
    """``<stem>.bvh``, ``<stem>.npy`` (features) and ``<stem>.zones.json``, atomically."""
    from ..data.cache import save_npy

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
