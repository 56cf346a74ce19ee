"""Import of an AnyTop-processed dataset (``cond.npy`` + ``motions/*.npy``) into our cache.

For users who already ran AnyTop's preprocessing on Truebones: the features, skeleton
conditions and statistics are taken as AnyTop computed them; only the name embeddings are ours.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import time
from pathlib import Path

import numpy as np

from ..motion import Character, Skeleton, foot_joints_for, truebones_characters
from ..utils.fs import atomic_write_text, save_npy
from ..utils.safe_npy import UnsafePickleError, load_npy_plain
from .cache import (
    MANIFEST,
    ClipRecord,
    character_dir,
    file_index,
    write_character,
)
from .names import make_embedder
from .preprocess import (
    PreprocessError,
    PreprocessOutcome,
    Summary,
    _check_out_dir,
    _update_name_embeddings,
    build_manifest,
    select_subset,
    settings_for,
)
from .stats import pooled_stats


def is_anytop_dir(path: Path) -> bool:
    return (path / "cond.npy").is_file() and (path / "motions").is_dir()


# What import_anytop reads of each character's entry of cond.npy.
REQUIRED_KEYS = (
    "joints_names",
    "parents",
    "offsets",
    "tpos_first_frame",
    "joint_relations",
    "joints_graph_dist",
)


def read_cond(path: Path) -> dict:
    """AnyTop's condition dict {character: {key: value}}, read without running code from the
    file (:func:`~nmb_lightning.utils.safe_npy.load_npy_plain`); every problem is one
    :class:`PreprocessError` naming the file."""
    try:
        arr = load_npy_plain(path)
        cond = arr.item() if arr.dtype.hasobject and arr.shape == () else None
    except UnsafePickleError as exc:
        raise PreprocessError(f"{path}: unsafe pickle, not loaded: {exc}") from None
    except (OSError, ValueError, EOFError) as exc:
        raise PreprocessError(f"{path}: not an AnyTop condition dict ({exc})") from None
    if not isinstance(cond, dict):
        raise PreprocessError(f"{path}: not an AnyTop condition dict (no dict inside)")
    for name, entry in cond.items():
        missing = [k for k in REQUIRED_KEYS if not isinstance(entry, dict) or k not in entry]
        if missing:
            raise PreprocessError(
                f"{path}: character {name!r} lacks {', '.join(missing)} "
                "(not an AnyTop condition dict)"
            )
    return cond


def character_of_stem(stem: str) -> str:
    """AnyTop's rule: the character is the text before the first underscore."""
    return stem.split("_", 1)[0]


def import_anytop(
    src: str | Path,
    out_dir: str | Path,
    *,
    subset: str = "all",
    embedder: str = "minilm",
    overwrite: bool = False,
) -> Summary:
    t0 = time.perf_counter()
    src, out_dir = Path(src).expanduser().resolve(), Path(out_dir).expanduser()
    cond = read_cond(src / "cond.npy")
    emb = make_embedder(embedder)
    settings = {**settings_for(embedder, emb.dim), "source": "anytop"}
    _check_out_dir(out_dir, settings, overwrite)
    by_char: dict[str, list[Path]] = {}
    for f in sorted((src / "motions").glob("*.npy")):
        by_char.setdefault(character_of_stem(f.stem), []).append(f)
    groups = {k: v.group for k, v in truebones_characters().items()}
    names = select_subset(sorted(set(by_char) & set(cond)), groups, subset)
    results, good = [], {}
    for name in names:
        c = cond[name]
        files = by_char[name]
        digest = hashlib.sha256(b"".join(f.read_bytes() for f in files)).hexdigest()[:32]
        cdir = character_dir(out_dir, name)
        shutil.rmtree(cdir, ignore_errors=True)
        skel = Skeleton(
            list(c["joints_names"]),
            np.asarray(c["parents"]),
            np.asarray(c["offsets"], dtype=np.float64),
        )
        clips, feats, skipped = [], [], []
        for f in files:
            x = np.load(f)
            if x.ndim != 3 or x.shape[1:] != (skel.n_joints, 13) or not np.isfinite(x).all():
                skipped.append((f.name, f"shape {x.shape} or values do not fit {name}"))
                continue
            save_npy(cdir / "clips" / f"{f.stem}.npy", x.astype(np.float32))
            clips.append(ClipRecord(f.stem, len(x), f"motions/{f.name}", (0, len(x) + 1), 1 / 24))
            feats.append(x)
        if not clips:
            results.append(PreprocessOutcome(name, "empty", skipped=skipped, reason="no clip fits"))
            continue
        mean, std = (
            (np.asarray(c["mean"]), np.asarray(c["std"])) if "mean" in c else (pooled_stats(feats))
        )
        face = list(c.get("face_joints") or truebones_characters().get(name).face_indices)
        foot = list(c.get("foot_indices") or foot_joints_for(skel, name))
        character = Character(
            name,
            tuple(skel.names),
            skel.parents,
            offsets=skel.offsets,
            scale=float(c.get("scale_factor", 1.0)),
            ground=float(c.get("ground_height", 0.0)),
            face_joints=face,
            foot_joints=foot,
            yaw_deg=-90.0 if name == "Anaconda" else 0.0,
            source="cond.npy",
            group=groups.get(name, "unknown"),
            rest_features=np.asarray(c["tpos_first_frame"], dtype=np.float32),
            mean=mean.astype(np.float32),
            std=std.astype(np.float32),
            relations=np.asarray(c["joint_relations"]).astype(np.int8),
            distances=np.asarray(c["joints_graph_dist"]).astype(np.int8),
            kinematic_chains=[
                list(ch) for ch in c.get("kinematic_chains", skel.kinematic_chains())
            ],
        )
        write_character(out_dir, character, clips, digest)
        good[name] = digest
        results.append(
            PreprocessOutcome(
                name, "done", len(clips), sum(len(x) for x in feats), skipped, input_hash=digest
            )
        )
    _update_name_embeddings(out_dir, list(good), emb)
    manifest = {
        **build_manifest(settings, src, subset, results, good),
        "files": file_index(out_dir),
        "created": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    atomic_write_text(out_dir / MANIFEST, json.dumps(manifest, indent=1) + "\n")
    return Summary(out_dir, results, time.perf_counter() - t0, True)
