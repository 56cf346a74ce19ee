"""Forward kinematics, batched over frames (numpy) and over batches (torch, differentiable).

Both walk the tree one *depth level* at a time, so the Python loop runs tree-depth times
(about 10-20 for Truebones creatures), not once per joint.
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # torch loads lazily: the numpy paths (preprocessing workers) never need it
    import torch

from .skeleton import depth_levels


@lru_cache(maxsize=256)
def _levels(parents: tuple[int, ...]) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    lv = depth_levels(np.asarray(parents, dtype=np.int64))
    par = np.asarray(parents, dtype=np.int64)
    return tuple((idx, par[idx]) for idx in lv[1:])


def forward_kinematics(
    rotations: np.ndarray, translations: np.ndarray, parents: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Global rotations (..., J, 3, 3) and positions (..., J, 3) from local ones.

    ``rotations``: local rotation matrices (..., J, 3, 3); ``translations``: local translations
    (..., J, 3) or rest offsets (J, 3) broadcast over the leading axes. The root's translation is
    its global position.
    """
    rotations = np.asarray(rotations, dtype=np.float64)
    translations = np.broadcast_to(np.asarray(translations, dtype=np.float64), rotations.shape[:-1])
    g_rot = np.empty_like(rotations)
    g_pos = np.empty(rotations.shape[:-1], dtype=np.float64)
    g_rot[..., 0, :, :] = rotations[..., 0, :, :]
    g_pos[..., 0, :] = translations[..., 0, :]
    for idx, par in _levels(tuple(int(p) for p in parents)):
        pr = g_rot[..., par, :, :]
        g_rot[..., idx, :, :] = pr @ rotations[..., idx, :, :]
        g_pos[..., idx, :] = g_pos[..., par, :] + (pr @ translations[..., idx, :, None])[..., 0]
    return g_rot, g_pos


def global_rotations(rotations: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """Global rotations (..., J, 3, 3) only: FK without the position work."""
    g_rot = np.empty_like(rotations)
    g_rot[..., 0, :, :] = rotations[..., 0, :, :]
    for idx, par in _levels(tuple(int(p) for p in parents)):
        g_rot[..., idx, :, :] = g_rot[..., par, :, :] @ rotations[..., idx, :, :]
    return g_rot


@lru_cache(maxsize=256)
def ancestor_matrix(parents: tuple[int, ...]) -> np.ndarray:
    """A (J, J) with A[j, k] = 1 when k is j or one of its ancestors, root excluded."""
    n = len(parents)
    a = np.zeros((n, n))
    for j in range(1, n):
        a[j] = a[parents[j]]
        a[j, j] = 1.0
    return a


def positions_from_global_rotations(
    g_rot: np.ndarray, offsets: np.ndarray, root: np.ndarray, parents: np.ndarray
) -> np.ndarray:
    """Global positions (F, J, 3) from global rotations (F, J, 3, 3), rest offsets (J, 3) and
    the root trajectory (F, 3): every bone vector at once, then one sum over ancestors."""
    par = np.asarray(parents)
    bones = np.einsum("fjab,jb->fja", g_rot[:, par[1:]], offsets[1:])
    anc = ancestor_matrix(tuple(int(p) for p in parents))[:, 1:]
    return root[:, None, :] + np.einsum("jk,fkc->fjc", anc, bones)


def forward_kinematics_torch(
    rotations: torch.Tensor, translations: torch.Tensor, parents: np.ndarray | list[int]
) -> tuple[torch.Tensor, torch.Tensor]:
    """Differentiable FK: same contract as :func:`forward_kinematics`, on torch tensors.

    A joint's parent always sits on the previous depth level, so each level is one batched
    matmul against the previous level's results; nothing autograd saved is modified in place.
    """
    import torch

    translations = translations.expand(*rotations.shape[:-1])
    plan = _torch_plan(tuple(int(p) for p in parents))
    dev = rotations.device
    rot_lv = [rotations[..., :1, :, :]]
    pos_lv = [translations[..., :1, :]]
    for idx, par_in_prev in plan.levels:
        it = torch.as_tensor(idx, device=dev)
        ip = torch.as_tensor(par_in_prev, device=dev)
        pr = rot_lv[-1].index_select(-3, ip)
        pp = pos_lv[-1].index_select(-2, ip)
        rot_lv.append(pr @ rotations.index_select(-3, it))
        pos_lv.append(pp + (pr @ translations.index_select(-2, it).unsqueeze(-1)).squeeze(-1))
    order = torch.as_tensor(plan.inverse, device=dev)
    return (
        torch.cat(rot_lv, dim=-3).index_select(-3, order),
        torch.cat(pos_lv, dim=-2).index_select(-2, order),
    )


class _TorchPlan:
    """Per-level joint indices, their parents' positions inside the previous level, and the
    permutation from level-concatenated order back to joint order."""

    def __init__(self, parents: tuple[int, ...]):
        lv = depth_levels(np.asarray(parents, dtype=np.int64))
        where = {}
        for level in lv:
            for k, j in enumerate(level):
                where[int(j)] = k
        self.levels = [
            (level, np.array([where[parents[j]] for j in level], dtype=np.int64))
            for level in lv[1:]
        ]
        concat = np.concatenate(lv)
        self.inverse = np.argsort(concat)


@lru_cache(maxsize=256)
def _torch_plan(parents: tuple[int, ...]) -> _TorchPlan:
    return _TorchPlan(parents)
