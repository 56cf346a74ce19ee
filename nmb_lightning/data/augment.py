"""Joint-count augmentation (spec D.5): remove end-effectors or insert a joint mid-bone.

Teaches the model that topology varies. Works on un-normalised arrays of one sample; the
caller normalises afterwards with the augmented statistics. Relations and distances are
recomputed from the new parents.
"""

from __future__ import annotations

import numpy as np

from ..motion import Skeleton
from ..motion.rotations import IDENTITY_6D

_JOINT_KEYS = ("rest", "names", "mean", "std")  # arrays whose first axis is the joint axis


def _with_parents(sample: dict, parents: np.ndarray) -> dict:
    skel = Skeleton([str(i) for i in range(len(parents))], parents, np.zeros((len(parents), 3)))
    sample["parents"] = parents
    sample["relations"] = skel.relations()
    sample["distances"] = skel.distances()
    sample["chains"] = skel.kinematic_chains()
    return sample


def remove_joints(sample: dict, rng: np.random.Generator, snake: bool = False) -> dict:
    """Drop ⌊rate·n⌋ chain end-effectors (rate in {0.1, 0.2, 0.3}) that never touch the ground
    in this clip (snakes: any end-effector)."""
    parents = sample["parents"]
    ends = sorted({c[-1] for c in sample["chains"] if len(c) > 1})
    if not snake:
        touching = sample["motion"][..., 12].max(axis=0) > 0
        ends = [j for j in ends if not touching[j]]
    count = int(np.floor(rng.choice([0.1, 0.2, 0.3]) * len(ends)))
    if count == 0:
        return sample
    drop = set(rng.choice(ends, size=count, replace=False).tolist())
    keep = np.array([j for j in range(len(parents)) if j not in drop])
    new_index = -np.ones(len(parents), dtype=np.int64)
    new_index[keep] = np.arange(len(keep))
    new_parents = np.where(parents[keep] >= 0, new_index[np.maximum(parents[keep], 0)], -1)
    out = dict(sample)
    out["motion"] = sample["motion"][:, keep]
    for k in _JOINT_KEYS:
        out[k] = sample[k][keep]
    return _with_parents(out, new_parents)


def add_joint(sample: dict, rng: np.random.Generator, max_joints: int = 143) -> dict:
    """Insert a joint between a single-child joint j and its (non-root) parent."""
    parents = sample["parents"]
    n = len(parents)
    if n >= max_joints:
        return sample
    n_children = np.bincount(parents[1:], minlength=n)
    cands = [j for j in range(1, n) if n_children[j] == 1 and parents[j] > 0]
    if not cands:
        return sample
    j = int(rng.choice(cands))
    p = int(parents[j])

    def insert(a: np.ndarray, axis: int, new: np.ndarray) -> np.ndarray:
        return np.insert(a, j, new, axis=axis)

    def mid(a: np.ndarray, axis: int) -> np.ndarray:
        return 0.5 * (np.take(a, j, axis=axis) + np.take(a, p, axis=axis))

    out = dict(sample)
    for key, axis in (("motion", 1), ("rest", 0), ("mean", 0)):
        a = sample[key]
        new = mid(a, axis)
        src = np.take(a, j, axis=axis)
        new[..., 3:9], new[..., 12] = src[..., 3:9], src[..., 12]
        a = insert(a, axis, new)
        # the old joint now hangs off the inserted one, which carries the bone's rotation
        jj = j + 1
        sl = (slice(None),) * axis + (jj,)
        a[sl + (slice(3, 9),)] = IDENTITY_6D
        out[key] = a
    out["std"] = insert(sample["std"], 0, sample["std"][j])
    out["names"] = insert(sample["names"], 0, mid(sample["names"], 0))
    shifted = np.where(parents >= j, parents + 1, parents)  # indices >= j move up by one
    new_parents = np.insert(shifted, j, p)
    new_parents[j + 1] = j
    return _with_parents(out, new_parents)
