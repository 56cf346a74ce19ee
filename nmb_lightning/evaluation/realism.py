"""A realism score beside the paper's FID, in which real motion nobody trained on ranks first
(issue 29; ``docs/manual/evaluation.md``).

FID (spec F.6) scores a transition by how its codes cover the two input clips' codes, so a
one-sided real window scores worse than an interpolation. :func:`~..metrics.functional.
realism` asks instead how far each moment of the motion lies from the nearest moment of real
motion. What counts as real decides the ranking, measured on the shipped model
(``reports/evaluation/realism/``): against the input clips alone, the NLA crossfade and the
model's transition stay closer to those clips than the zoo's real transition does (a real
transition passes through gaits no clip holds), so a clips-only reference ranks real motion
below them. The reference here is therefore the character's real motion of *other* takes:
the same characters generated with other zoo seeds (other cadences and sways, other clip
lengths), their clips and their real transitions. The candidates' own seed is never in it,
so the zoo's exact transition of the evaluated pair is real motion of another take than any
in the reference (the same kind of transition, a different performance of it).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..metrics import feature_positions
from ..metrics import functional as F
from ..motion import read_clip

WINDOW = 8  # frames of a window: about a quarter of a gait cycle at 30 fps


def reference_seeds(raw: Path, n: int = 3) -> tuple[int, int, int]:
    """The first ``n`` zoo seeds from 1 up that are not ``raw``'s own (its ``zoo.json``)."""
    own = json.loads((Path(raw) / "zoo.json").read_text()).get("seed", 0)
    return tuple(k for k in range(1, n + 2) if k != own)[:n]


def other_takes(raw: Path, seed: int) -> Path:
    """Zoo ``raw`` generated again with ``seed`` (its ``frames_scale`` kept), beside it under
    ``<raw>.takes/``; generated once, atomically."""
    from ..utils.fs import atomic_dir
    from ..zoo.generate import generate_zoo

    raw = Path(raw)
    scale = json.loads((raw / "zoo.json").read_text()).get("frames_scale", 1.0)
    target = raw.parent / f"{raw.name}.takes" / f"seed_{seed}"
    if not (target / "zoo.json").is_file():
        with atomic_dir(target) as tmp:
            generate_zoo(tmp, seed=seed, frames_scale=scale)
    return target


def zoo_reference(
    raw: Path, character, names: list[str], seeds: tuple[int, ...] | None = None
) -> list[np.ndarray]:
    """The real motion of ``character`` (a :class:`~..motion.Character` of zoo ``raw``'s
    characters, its joints ``names``) in other zoo seeds (default :func:`reference_seeds`:
    never ``raw``'s own): its clips and its ground-truth transitions there, processed as
    its own clips are, as metric positions decoded from their features (as every candidate
    and reference of the study, whatever the evaluation's ``metric_source``)."""
    out = []
    for seed in reference_seeds(raw) if seeds is None else seeds:
        other = other_takes(raw, seed)
        files = sorted((other / character.name).glob("__*.bvh"))
        files += sorted((other / "ground_truth" / "blend").glob(f"{character.name}__*.bvh"))
        for path in files:
            _, feats = character.process(read_clip(path))
            out.append(feature_positions(feats, names))
    return out


def around(motion: np.ndarray, transition: tuple[int, int], window: int = WINDOW) -> np.ndarray:
    """The transition's frames with ``window`` − 1 frames on each side: every window that
    holds a transition frame, the seams with the input clips among them."""
    s, e = transition
    return motion[max(0, s - (window - 1)) : min(len(motion), e + window - 1)]


def scores(
    motions: dict[str, tuple[np.ndarray, tuple[int, int]]], reference: list[np.ndarray]
) -> dict[str, float]:
    """Each candidate's realism (lower is more like the real reference), the reference's
    windows built once for all of them."""
    values = F.realism_of([around(m, span) for m, span in motions.values()], reference, WINDOW)
    return dict(zip(motions, values, strict=True))
