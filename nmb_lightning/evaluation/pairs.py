"""Benchmark pair lists (spec F.1): action categories from file names, in-/cross-skeleton pairs.

Lists are plain text, one ``Character/stem`` per line, ``ref.txt`` line k paired with
``tgt.txt`` line k, so a generated benchmark can be committed and reused.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..data.cache import MotionCache
from ..utils.fs import atomic_write_text

CATEGORIES = ("walk", "run", "idle", "attack", "die", "other")
KEYWORDS = {  # checked in this order; the first hit names the category
    "die": ("die", "death", "dead", "fall", "shot", "expire", "knock"),
    "attack": (
        "attack",
        "bite",
        "strike",
        "sting",
        "swat",
        "headbutt",
        "tailwhip",
        "tail_whip",
        "claw",
        "peck",
        "kick",
        "punch",
    ),
    "run": ("run", "dash", "gallop", "sprint", "scurry", "scramble", "charge"),
    "walk": ("walk", "fly", "swim", "trot", "glide", "strafe", "crawl", "slither", "forward"),
    "idle": ("idle", "stand", "breath", "rest", "look"),
}


def category(name: str) -> str:
    """The action category of a clip from its file name."""
    n = re.sub(r"[^a-z]+", "_", name.lower())
    for cat, words in KEYWORDS.items():
        if any(w in n for w in words):
            return cat
    return "other"


def clip_table(cache: MotionCache, min_length: int = 40) -> list[tuple[str, str, str]]:
    """(character, stem, category) of every clip of at least ``min_length`` frames."""
    out = []
    for name in sorted(cache.characters):
        for c in cache.clips[name]:
            if c.n_frames >= min_length:
                out.append((name, c.stem, category(Path(c.source).stem)))
    return out


def make_pairs(
    cache: MotionCache,
    mode: str = "in_skel",
    cats: str = "all_all",
    n_per_skel: int = 5,
    min_length: int = 40,
    seed: int = 42,
) -> list[tuple[str, str]]:
    """Pairs as ``Character/stem`` strings. ``cats``: ``A_B`` with A, B in the categories or
    ``all``. in_skel: up to N refs per character, each with a random other clip of the same
    character; x_skel: each with a random clip of another character."""
    if mode not in ("in_skel", "x_skel"):
        raise ValueError(f"unknown pair mode {mode!r} (choose in_skel, x_skel)")
    try:
        a, b = cats.split("_")
    except ValueError:
        raise ValueError(
            f"category pair must look like walk_run or all_all, got {cats!r}"
        ) from None
    for c in (a, b):
        if c != "all" and c not in CATEGORIES:
            raise ValueError(f"unknown category {c!r} (choose all, {', '.join(CATEGORIES)})")
    rng = np.random.default_rng(seed)
    table = clip_table(cache, min_length)
    refs = [t for t in table if a in ("all", t[2])]
    tgts = [t for t in table if b in ("all", t[2])]
    by_char: dict[str, list] = {}
    for t in refs:
        by_char.setdefault(t[0], []).append(t)
    pairs = []
    for char in sorted(by_char):
        mine = by_char[char]
        picks = rng.choice(len(mine), size=min(n_per_skel, len(mine)), replace=False)
        for k in sorted(picks):
            ref = mine[k]
            if mode == "in_skel":
                cand = [t for t in tgts if t[0] == char and t[1] != ref[1]] or [
                    t for t in tgts if t[0] == char
                ]
            else:
                cand = [t for t in tgts if t[0] != char]
            if not cand:
                continue
            tgt = cand[int(rng.integers(len(cand)))]
            pairs.append((f"{ref[0]}/{ref[1]}", f"{tgt[0]}/{tgt[1]}"))
    return pairs


def write_pairs(folder: Path, pairs: list[tuple[str, str]]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    atomic_write_text(folder / "ref.txt", "".join(f"{r}\n" for r, _ in pairs))
    atomic_write_text(folder / "tgt.txt", "".join(f"{t}\n" for _, t in pairs))


def read_pairs(folder: Path) -> list[tuple[str, str]]:
    """Pairs from ``folder/ref.txt`` and ``folder/tgt.txt`` (same number of lines)."""
    for name in ("ref.txt", "tgt.txt"):
        if not (folder / name).is_file():
            raise ValueError(
                f"{folder / name}: no such pairs file (pairs.dir holds <setting>/ref.txt, tgt.txt)"
            )
    refs = [ln.strip() for ln in (folder / "ref.txt").read_text().splitlines() if ln.strip()]
    tgts = [ln.strip() for ln in (folder / "tgt.txt").read_text().splitlines() if ln.strip()]
    if len(refs) != len(tgts):
        raise ValueError(f"{folder}: ref.txt has {len(refs)} lines, tgt.txt {len(tgts)}")
    return list(zip(refs, tgts, strict=True))
