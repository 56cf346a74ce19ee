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
so the zoo's exact transition of the evaluated pair is held-out real motion.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..metrics import flatten_positions
from ..metrics import functional as F
from ..motion import positions_from_features, read_clip
from ..zoo.folder import ensure_zoo

SEEDS = (1, 2, 3)  # the held-out takes' zoo seeds (the evaluated zoo is seed 0)
WINDOW = 8  # frames of a window: about a quarter of a gait cycle at 30 fps


def zoo_reference(
    raw: Path, character, names: list[str], seeds: tuple[int, ...] = SEEDS
) -> list[np.ndarray]:
    """The real motion of ``character`` (a :class:`~..motion.Character` of zoo ``raw``'s
    characters, its joints ``names``) in other zoo seeds: its clips and its ground-truth
    transitions there, processed as its own clips are, as metric positions. The seeds' zoos
    are generated beside ``raw`` on first use."""
    out = []
    for seed in seeds:
        other = ensure_zoo(Path(raw).parent.parent, seed)
        files = sorted((other / character.name).glob("__*.bvh"))
        files += sorted((other / "ground_truth" / "blend").glob(f"{character.name}__*.bvh"))
        for path in files:
            _, feats = character.process(read_clip(path))
            pos = positions_from_features(feats.astype(np.float64))
            out.append(flatten_positions(pos, names))
    return out


def around(motion: np.ndarray, transition: tuple[int, int], window: int = WINDOW) -> np.ndarray:
    """The transition's frames with ``window`` − 1 frames on each side: every window that
    holds a transition frame, the seams with the input clips among them."""
    s, e = transition
    return motion[max(0, s - (window - 1)) : min(len(motion), e + window - 1)]


def scores(
    motions: dict[str, tuple[np.ndarray, tuple[int, int]]], reference: list[np.ndarray]
) -> dict[str, float]:
    """Each candidate's realism (lower is more like the real reference)."""
    return {
        name: F.realism(around(motion, span), reference, WINDOW)
        for name, (motion, span) in motions.items()
    }
