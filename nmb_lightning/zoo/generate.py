"""A deterministic procedural creature zoo: the project's embedded default dataset.

Real Truebones data cannot be shipped, so this module writes a folder laid out like the Truebones
Zoo download (``<Character>/<Character>_TPOSE.bvh``, ``<Character>/__Walk.bvh``, …, 30 fps) for
creatures of five topology families, plus ``characters.tsv`` (groups), ``face_joints.tsv`` and
``zoo.json``. Every clip is a parameter set (:class:`GaitParams`) rendered on a skeleton
(:class:`CharacterSpec`), so the same parameters on another skeleton, or eased into another
set, are exact references: ``ground_truth/`` holds such retargeting and blending clips, indexed
in ``ground_truth/index.json``.

Command line: ``python -m nmb_lightning.commands.zoo OUT_DIR [--seed N]``.
"""

from __future__ import annotations

import dataclasses
import json
import os
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..motion.bvh import save_bvh
from ..motion.motion import Motion
from ..utils.fs import atomic_write_text
from .gaits import DEFAULT_GAITS, MOTIONS, GaitParams, jitter, make_tracks
from .render import FRAME_TIME, render_tracks, rest_motion
from .rigs import CharacterSpec, _Rig, build_rig

__all__ = [
    "DEFAULT_CHARACTERS",
    "DEFAULT_GAITS",
    "FRAME_TIME",
    "MOTIONS",
    "CharacterSpec",
    "GaitParams",
    "build_rig",
    "default_character",
    "generate_zoo",
    "render",
    "render_blend",
    "zoo_characters",
]

# The zoo: five topology families, 10 to 58 joints, sizes of 6 to 400 raw units, and each its
# own facing in the raw files.
DEFAULT_CHARACTERS: tuple[CharacterSpec, ...] = (
    CharacterSpec(
        "Velociraptor",
        "bipeds",
        "biped",
        90.0,
        facing_deg=90.0,
        feet="digitigrade",
        spine=3,
        neck=3,
        neck_deg=40.0,
        torso_deg=80.0,
        body_length=1.1,
        tail=8,
        tail_length=1.6,
        toes=2,
        arms="small",
        jaw=True,
        sway_gain=1.2,
    ),
    CharacterSpec(
        "Goblin",
        "bipeds",
        "biped",
        95.0,
        facing_deg=-90.0,
        spine=3,
        neck=1,
        neck_deg=5.0,
        arms="human",
        root="Hips",
        position_channels=True,
    ),
    CharacterSpec(
        "Chick",
        "bipeds",
        "biped",
        15.0,
        facing_deg=180.0,
        feet="tiny",
        spine=1,
        neck=0,
        torso_deg=50.0,
        body_length=0.8,
        cadence=1.6,
    ),
    CharacterSpec(
        "Wolf",
        "quadrupeds",
        "quadruped",
        60.0,
        facing_deg=0.0,
        feet="digitigrade",
        spine=3,
        neck=2,
        neck_deg=55.0,
        body_length=1.3,
        tail=5,
        tail_length=0.9,
        tail_deg=-25.0,
        jaw=True,
        walk_pattern="wave",
        run_pattern="gallop",
    ),
    CharacterSpec(
        "Pony",
        "quadrupeds",
        "quadruped",
        120.0,
        facing_deg=-135.0,
        feet="ungulate",
        spine=3,
        neck=3,
        neck_deg=35.0,
        body_length=1.1,
        tail=4,
        tail_length=0.6,
        tail_deg=-50.0,
        cadence=0.8,
        walk_pattern="wave",
        run_pattern="gallop",
        position_channels=True,
    ),
    CharacterSpec(
        "Gecko",
        "quadrupeds",
        "quadruped",
        7.0,
        facing_deg=30.0,
        feet="sprawled",
        spine=3,
        neck=1,
        neck_deg=70.0,
        body_length=4.0,
        tail=10,
        tail_length=6.0,
        tail_deg=-2.0,
        toes=2,
        jaw=True,
        cadence=1.4,
        sway_gain=2.5,
    ),
    CharacterSpec(
        "Beetle",
        "millipeds",
        "arthropod",
        8.0,
        facing_deg=-90.0,
        legs=6,
        body_length=4.0,
        antennae=2,
        abdomen=1,
        cadence=2.0,
    ),
    CharacterSpec(
        "Stickbug",
        "millipeds",
        "arthropod",
        6.0,
        facing_deg=60.0,
        legs=6,
        body_length=8.0,
        reach=1.6,
        antennae=3,
        abdomen=3,
        cadence=1.6,
    ),
    CharacterSpec(
        "Tarantula",
        "millipeds",
        "arthropod",
        10.0,
        facing_deg=180.0,
        legs=8,
        body_length=3.0,
        reach=1.4,
        arms="palps",
        abdomen=2,
        cadence=1.8,
    ),
    CharacterSpec(
        "Deathstalker",
        "millipeds",
        "arthropod",
        9.0,
        facing_deg=90.0,
        legs=8,
        body_length=3.5,
        reach=1.1,
        arms="claws",
        abdomen=1,
        tail=6,
        tail_length=1.5,
        cadence=1.7,
    ),
    CharacterSpec("Viper", "snakes", "snake", 150.0, facing_deg=-45.0, spine=5, tail=8),
    CharacterSpec(
        "Boa",
        "snakes",
        "snake",
        400.0,
        facing_deg=120.0,
        spine=12,
        tail=18,
        root="Hips",
        cadence=0.7,
    ),
    CharacterSpec(
        "Raven",
        "flying",
        "biped",
        25.0,
        facing_deg=-90.0,
        feet="digitigrade",
        spine=2,
        neck=2,
        neck_deg=20.0,
        torso_deg=45.0,
        body_length=0.9,
        tail=2,
        tail_length=0.8,
        tail_deg=10.0,
        toes=2,
        wings=4,
        wing_span=2.4,
        jaw=True,
        redundant_root=True,
        cadence=1.5,
        wingbeat=4.0,
    ),
    CharacterSpec(
        "Wyvern",
        "flying",
        "biped",
        150.0,
        facing_deg=0.0,
        feet="digitigrade",
        spine=3,
        neck=5,
        neck_deg=45.0,
        torso_deg=75.0,
        body_length=1.2,
        tail=10,
        tail_length=2.0,
        toes=3,
        wings=3,
        wing_span=1.8,
        wing_fingers=2,
        jaw=True,
        cadence=0.6,
        wingbeat=1.2,
    ),
)

VERSION = 2  # 2: local rotations without 180° twist flips (continuous_branches)
OVERLAP = 30
CLIP_LENGTHS = {
    "Walk": (120, 300),
    "Run": (80, 220),
    "Idle": (150, 320),
    "Attack": (60, 150),
    "Turn": (140, 300),
}
RETARGETS = (  # (source character, target character, motion)
    ("Velociraptor", "Wyvern", "Walk"),
    ("Goblin", "Velociraptor", "Run"),
    ("Wolf", "Pony", "Walk"),
    ("Wolf", "Gecko", "Turn"),
    ("Beetle", "Tarantula", "Walk"),
    ("Tarantula", "Deathstalker", "Attack"),
    ("Viper", "Boa", "Walk"),
    ("Chick", "Raven", "Idle"),
    ("Goblin", "Wolf", "Walk"),
    ("Pony", "Beetle", "Run"),  # across body plans
)
BLENDS = (  # (character, ref motion, tgt motion)
    ("Goblin", "Idle", "Walk"),
    ("Wolf", "Walk", "Run"),
    ("Velociraptor", "Walk", "Run"),
    ("Beetle", "Walk", "Turn"),
    ("Boa", "Idle", "Walk"),
    ("Raven", "Walk", "Idle"),
    ("Deathstalker", "Walk", "Attack"),
    ("Pony", "Run", "Walk"),
)


@lru_cache(maxsize=64)
def _rig(spec: CharacterSpec) -> _Rig:
    return build_rig(spec)


def default_character(name: str) -> CharacterSpec:
    """The default character called ``name``; ``KeyError`` lists the names."""
    for spec in DEFAULT_CHARACTERS:
        if spec.name == name:
            return spec
    names = ", ".join(c.name for c in DEFAULT_CHARACTERS)
    raise KeyError(f"no zoo character {name!r} (choose {names})")


def _spec(character: CharacterSpec | str) -> CharacterSpec:
    return default_character(character) if isinstance(character, str) else character


def _gait(gait: GaitParams | str) -> GaitParams:
    return DEFAULT_GAITS[gait] if isinstance(gait, str) else gait


def render(
    character: CharacterSpec | str,
    gait: GaitParams | str,
    n_frames: int,
    *,
    frame_time: float = FRAME_TIME,
) -> Motion:
    """Render one parameter set on one character (names pick the defaults): the same ``gait``
    on two characters is the retargeting ground truth of one onto the other."""
    rig = _rig(_spec(character))
    return render_tracks(rig, make_tracks(rig, _gait(gait), n_frames, 1.0 / frame_time), frame_time)


def render_blend(
    character: CharacterSpec | str,
    ref: GaitParams | str,
    tgt: GaitParams | str,
    n_ref: int,
    n_tgt: int,
    overlap: int = OVERLAP,
    *,
    frame_time: float = FRAME_TIME,
) -> Motion:
    """The blending ground truth of ``ref`` into ``tgt``: ``n_ref + n_tgt - overlap`` frames,
    ``ref`` up to frame ``n_ref - overlap``, its parameters eased into ``tgt``'s over
    ``[n_ref - overlap, n_ref)`` with the cycle phase kept continuous, ``tgt`` after."""
    if not 0 < overlap <= min(n_ref, n_tgt):
        raise ValueError(f"overlap {overlap} must be in 1..min(n_ref, n_tgt) = {min(n_ref, n_tgt)}")
    rig = _rig(_spec(character))
    tracks = make_tracks(
        rig,
        _gait(ref),
        n_ref + n_tgt - overlap,
        1.0 / frame_time,
        tgt=_gait(tgt),
        window=(n_ref - overlap, n_ref),
    )
    return render_tracks(rig, tracks, frame_time)


def zoo_characters(seed: int = 0) -> list[CharacterSpec]:
    """The default characters with a seeded personal style (cadence, swing amplitude)."""
    out = []
    for i, spec in enumerate(DEFAULT_CHARACTERS):
        rng = np.random.default_rng([seed, i])
        out.append(
            dataclasses.replace(
                spec,
                cadence=spec.cadence * rng.uniform(0.93, 1.07),
                sway_gain=spec.sway_gain * rng.uniform(0.85, 1.15),
            )
        )
    return out


def generate_zoo(out_dir: str | os.PathLike, seed: int = 0, frames_scale: float = 1.0) -> dict:
    """Write the zoo under ``out_dir`` and return its ground-truth index (also written as
    ``ground_truth/index.json``). The same seed gives byte-identical files; ``frames_scale``
    shortens (or lengthens) every clip, e.g. for quick tests."""
    out = Path(out_dir)
    specs = zoo_characters(seed)
    takes: dict[tuple[str, str], tuple[GaitParams, int]] = {}
    characters, clips = [], []
    for ci, spec in enumerate(specs):
        rig = _rig(spec)
        tpose = f"{spec.name}/{spec.name}_TPOSE.bvh"
        save_bvh(rest_motion(rig), out / tpose)
        files = [tpose]
        for mi, motion in enumerate(MOTIONS):
            rng = np.random.default_rng([seed, ci, mi])
            gait = jitter(DEFAULT_GAITS[motion], rng)
            n = max(
                2, round(int(rng.integers(*CLIP_LENGTHS[motion], endpoint=True)) * frames_scale)
            )
            path = f"{spec.name}/__{motion}.bvh"
            save_bvh(render(spec, gait, n), out / path)
            takes[spec.name, motion] = (gait, n)
            files.append(path)
            clips.append(
                {
                    "path": path,
                    "character": spec.name,
                    "motion": motion,
                    "frames": n,
                    "gait": gait.to_dict(),
                }
            )
        characters.append(
            {
                "name": spec.name,
                "group": spec.group,
                "plan": spec.plan,
                "joints": len(rig.names),
                "face_joints": list(rig.face_joints),
                "files": files,
                "spec": dataclasses.asdict(spec),
            }
        )
    by_name = {s.name: s for s in specs}
    entries = [_retarget(out, by_name, takes, *r) for r in RETARGETS]
    entries += [_blend(out, by_name[c], takes, c, a, b) for c, a, b in BLENDS]
    index = {
        "generator": __name__,
        "version": VERSION,
        "seed": seed,
        "frames_scale": frames_scale,
        "frame_time": FRAME_TIME,
        "entries": entries,
    }
    _write_tables(out, specs)
    _write_json(out / "ground_truth" / "index.json", index)
    _write_json(
        out / "zoo.json",
        {
            "generator": __name__,
            "version": VERSION,
            "seed": seed,
            "frames_scale": frames_scale,
            "frame_time": FRAME_TIME,
            "characters": characters,
            "clips": clips,
            "ground_truth": "ground_truth/index.json",
        },
    )
    return index


def _retarget(
    out: Path, specs: dict[str, CharacterSpec], takes, src: str, tgt: str, motion: str
) -> dict:
    gait, n = takes[src, motion]
    gt = f"ground_truth/retarget/{src}__to__{tgt}__{motion}.bvh"
    save_bvh(render(specs[tgt], gait, n), out / gt)
    return {
        "kind": "retarget",
        "src_character": src,
        "src_clip": f"{src}/__{motion}.bvh",
        "tgt_character": tgt,
        "motion": motion,
        "frames": n,
        "gt": gt,
    }


def _blend(out: Path, spec: CharacterSpec, takes, name: str, ref: str, tgt: str) -> dict:
    (g_ref, n_ref), (g_tgt, n_tgt) = takes[name, ref], takes[name, tgt]
    overlap = min(OVERLAP, n_ref // 2, n_tgt // 2)
    gt = f"ground_truth/blend/{name}__{ref}__to__{tgt}.bvh"
    save_bvh(render_blend(spec, g_ref, g_tgt, n_ref, n_tgt, overlap), out / gt)
    total = n_ref + n_tgt - overlap
    zones = {
        "ref_s": 0,
        "ref_e": n_ref,
        "tgt_s": n_ref - overlap,
        "tgt_e": total,
        "overlap_s": n_ref - overlap,
        "overlap_e": n_ref,
    }
    return {
        "kind": "blend",
        "character": name,
        "ref_clip": f"{name}/__{ref}.bvh",
        "tgt_clip": f"{name}/__{tgt}.bvh",
        "overlap": overlap,
        "frames": total,
        "gt": gt,
        "zones": zones,
    }


def _write_tables(out: Path, specs: list[CharacterSpec]) -> None:
    groups = ["character\tgroup"] + [f"{s.name}\t{s.group}" for s in specs]
    atomic_write_text(out / "characters.tsv", "\n".join(groups) + "\n")
    face = ["character\tr_hip\tl_hip\tr_shoulder\tl_shoulder"]
    face += ["\t".join([s.name, *_rig(s).face_joints]) for s in specs]
    atomic_write_text(out / "face_joints.tsv", "\n".join(face) + "\n")


def _write_json(path: Path, obj: dict) -> None:
    atomic_write_text(path, json.dumps(obj, indent=1, sort_keys=True) + "\n")
