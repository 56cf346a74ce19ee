"""Per-character facts: the Truebones Zoo table (groups, quirks) and face-joint resolution.

Face joints resolve, in order, from (1) joint names given by the caller, (2) the name tables
(``$NMB_FACE_JOINTS`` files, then the packaged ``data/face_joints.tsv``), (3) AnyTop's
published per-character indices (valid for the original Truebones rigs; rejected when the
joints they point at are named for the wrong side), (4) a name heuristic (R/L + thigh/hip/
upper-leg and shoulder/clavicle/upper-arm/forearm), else a :class:`FaceJointsError` that asks
for the four names.
"""

from __future__ import annotations

import csv
import os
import re
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

from .skeleton import Skeleton

FACE_ROLES = ("r_hip", "l_hip", "r_shoulder", "l_shoulder")
SNAKE_GROUP = "snakes"
_HIP_WORDS = ("thigh", "upperleg", "upleg", "hip")
_SHOULDER_WORDS = ("upperarm", "shoulder", "clavicle", "forearm")


class FaceJointsError(ValueError):
    """The four face joints of a skeleton could not be determined."""


@dataclass(frozen=True)
class _TableRow:
    """One row of the Truebones character table (private: callers read its fields)."""

    name: str
    group: str
    face_indices: tuple[int, int, int, int]
    yaw_deg: float
    grounded: bool
    connected_to_ground: bool


def _rows(text: str) -> list[dict[str, str]]:
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    return list(csv.DictReader(lines, delimiter="\t"))


@lru_cache(maxsize=8)
def _packaged(name: str) -> str:
    return resources.files("nmb_lightning.motion").joinpath("data", name).read_text("utf-8")


@lru_cache(maxsize=1)
def truebones_characters() -> dict[str, _TableRow]:
    """The 70 Truebones Zoo characters (spec G.1/G.5), keyed by folder name."""
    out = {}
    for r in _rows(_packaged("truebones_characters.tsv")):
        idx = tuple(int(v) for v in r["face_indices"].split(","))
        out[r["character"]] = _TableRow(
            r["character"],
            r["group"],
            idx,
            float(r["yaw_deg"]),
            r["grounded"] == "1",
            r["connected_to_ground"] == "1",
        )
    return out


def character_info(name: str | None) -> _TableRow | None:
    return truebones_characters().get(name) if name else None


def face_joint_table(extra: tuple[str, ...] = ()) -> list[dict[str, str]]:
    """Name rows: caller files, then ``$NMB_FACE_JOINTS`` files, then the packaged table."""
    env = tuple(p for p in os.environ.get("NMB_FACE_JOINTS", "").split(os.pathsep) if p)
    rows: list[dict[str, str]] = []
    for path in (*extra, *env):
        try:
            rows += _rows(Path(path).read_text("utf-8"))
        except OSError as exc:
            raise FaceJointsError(f"{path}: cannot read face-joint table ({exc})") from None
    return rows + _packaged_face_rows()


@lru_cache(maxsize=1)
def _packaged_face_rows() -> list[dict[str, str]]:
    return _rows(_packaged("face_joints.tsv"))


def _tokens(name: str) -> list[str]:
    base = name.rsplit(":", 1)[-1]
    parts = re.split(r"[_\.\-\s]+", base)
    out = []
    for p in parts:
        out += re.split(r"(?<=[a-z0-9])(?=[A-Z])|(?<=[A-Z])(?=[A-Z][a-z])", p)
    return [t.lower() for t in out if t]


def joint_side(name: str) -> str | None:
    """'R', 'L' or None from side markers in a joint name (``Bip01_R_Thigh``, ``LeftUpLeg``)."""
    toks = _tokens(name)
    right = any(t in ("r", "right") for t in toks)
    left = any(t in ("l", "left") for t in toks)
    return "R" if right and not left else "L" if left and not right else None


def _heuristic(skel: Skeleton) -> list[int] | None:
    depth = {}
    for d, level in enumerate(skel.levels):
        for j in level:
            depth[int(j)] = d
    picks = []
    for words, side in (
        (_HIP_WORDS, "R"),
        (_HIP_WORDS, "L"),
        (_SHOULDER_WORDS, "R"),
        (_SHOULDER_WORDS, "L"),
    ):
        found = None
        for w in words:
            cands = [
                j
                for j, n in enumerate(skel.names)
                if w in n.rsplit(":", 1)[-1].lower() and joint_side(n) == side
            ]
            if cands:
                found = min(cands, key=lambda j: (depth[j], j))
                break
        if found is None:
            return None
        picks.append(found)
    return picks


def _sides_consistent(skel: Skeleton, idx: list[int]) -> bool:
    expected = ("R", "L", "R", "L")
    return all(joint_side(skel.names[j]) in (None, e) for j, e in zip(idx, expected, strict=True))


def resolve_face_joints(
    skel: Skeleton,
    character: str | None = None,
    names: list[str] | tuple[str, ...] | None = None,
    tables: tuple[str, ...] = (),
) -> list[int]:
    """Indices of [right hip, left hip, right shoulder, left shoulder] in ``skel``."""
    if names is not None:
        if len(names) != 4:
            raise FaceJointsError(
                f"face joints need 4 names ({', '.join(FACE_ROLES)}), got {len(names)}"
            )
        missing = [n for n in names if n not in skel.names]
        if missing:
            raise FaceJointsError(
                f"face joint(s) {', '.join(map(repr, missing))} not in the "
                f"skeleton (joints: {', '.join(skel.names)})"
            )
        return [skel.names.index(n) for n in names]
    for row in face_joint_table(tables):
        if row["character"] != character:
            continue
        wanted = [row[r] for r in FACE_ROLES]
        if all(n in skel.names for n in wanted):
            return [skel.names.index(n) for n in wanted]
    info = character_info(character)
    if info is not None and max(info.face_indices) < skel.n_joints:
        idx = list(info.face_indices)
        if _sides_consistent(skel, idx):
            return idx
    picks = _heuristic(skel)
    if picks is not None:
        return picks
    who = f"character {character!r}" if character else "this skeleton"
    raise FaceJointsError(
        f"cannot determine the face joints of {who}: name the right hip, left hip, right "
        "shoulder and left shoulder joints (e.g. face_joints=[...] or a row in a TSV pointed "
        "to by NMB_FACE_JOINTS)"
    )


def foot_joints_for(
    skel: Skeleton, character: str | None = None, group: str | None = None
) -> list[int]:
    """Foot joints by the G.4 name rule; every joint for snakes (``group``, else the table)."""
    if group is None:
        info = character_info(character)
        group = info.group if info else None
    return skel.foot_joints(all_joints=group == SNAKE_GROUP)
