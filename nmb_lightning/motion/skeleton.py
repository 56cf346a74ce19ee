"""A character's topology and the conditions derived from it (spec B.2, B.3, B.6, G.4).

``Skeleton`` is a light, immutable view (names, parents, offsets); every derived quantity is
computed on demand and cached, so it costs nothing until asked for.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

# Relation codes of R_S (spec B.2).
REL_SELF, REL_PARENT, REL_CHILD, REL_SIBLING, REL_NONE, REL_END_EFFECTOR = range(6)
MAX_PATH_LEN = 5
FOOT_KEYWORDS = ("toe", "foot", "phalanx", "hoof", "ashi")


def same_topology(names_a, parents_a, names_b, parents_b) -> bool:
    """Two skeletons are one when they name the same joints in the same order with the same
    parents: the criterion preprocessing groups a character's clips by, and every in-skeleton
    check (crossfades, canonicalisation, a checkpoint's trained characters) uses."""
    return tuple(names_a) == tuple(names_b) and np.array_equal(
        np.asarray(parents_a, dtype=np.int64), np.asarray(parents_b, dtype=np.int64)
    )


def depth_levels(parents: np.ndarray) -> list[np.ndarray]:
    """Joint indices grouped by tree depth (root first); parents must precede children."""
    depth = np.zeros(len(parents), dtype=np.int64)
    for j in range(1, len(parents)):
        depth[j] = depth[parents[j]] + 1
    return [np.flatnonzero(depth == d) for d in range(int(depth.max()) + 1)] if len(depth) else []


@dataclass(frozen=True, eq=False)
class Skeleton:
    """Joint names, parent indices (root = -1, parents before children) and rest offsets (J, 3)."""

    names: tuple[str, ...]
    parents: np.ndarray
    offsets: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        parents = np.asarray(self.parents, dtype=np.int64)
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "parents", parents)
        object.__setattr__(self, "offsets", np.asarray(self.offsets, dtype=np.float64))
        n = len(self.names)
        if parents.shape != (n,) or self.offsets.shape != (n, 3):
            raise ValueError(
                f"skeleton arrays disagree: {n} names, parents {parents.shape}, "
                f"offsets {self.offsets.shape}"
            )
        if n == 0 or parents[0] != -1 or np.any(parents[1:] < 0):
            raise ValueError("skeleton needs exactly one root, at index 0")
        if np.any(parents[1:] >= np.arange(1, n)):
            raise ValueError("every parent must come before its child")

    @property
    def n_joints(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        """Index of joint ``name``; ``KeyError`` naming the skeleton's joints if absent."""
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"no joint named {name!r} (joints: {', '.join(self.names)})") from None

    @cached_property
    def children(self) -> tuple[tuple[int, ...], ...]:
        kids: list[list[int]] = [[] for _ in self.names]
        for j in range(1, self.n_joints):
            kids[self.parents[j]].append(j)
        return tuple(tuple(k) for k in kids)

    @cached_property
    def levels(self) -> list[np.ndarray]:
        return depth_levels(self.parents)

    def descendants(self, j: int) -> list[int]:
        """``j`` and every joint below it, in index order."""
        out, stack = [], [j]
        while stack:
            k = stack.pop()
            out.append(k)
            stack.extend(self.children[k])
        return sorted(out)

    # --- conditions ---------------------------------------------------------------------------
    def relations(self) -> np.ndarray:
        """R_S (J, J) int codes: entry (i, j) is the relation of joint j seen from joint i."""
        p = self.parents
        n = self.n_joints
        rel = np.full((n, n), REL_NONE, dtype=np.int64)
        same_parent = (p[:, None] == p[None, :]) & (p[:, None] >= 0)
        rel[same_parent] = REL_SIBLING
        idx = np.arange(1, n)
        rel[p[idx], idx] = REL_CHILD  # j's parent is i
        rel[idx, p[idx]] = REL_PARENT  # j is i's parent
        leaf = np.array([len(c) == 0 for c in self.children])
        rel[np.arange(n), np.arange(n)] = np.where(leaf, REL_END_EFFECTOR, REL_SELF)
        return rel

    def distances(self, max_len: int = MAX_PATH_LEN) -> np.ndarray:
        """D_S (J, J) int: tree hop counts clipped at ``max_len``."""
        n = self.n_joints
        dist = np.zeros((n, n), dtype=np.int64)
        for j in range(1, n):
            # j is one hop further than its parent from every earlier joint.
            dist[j, :j] = dist[self.parents[j], :j] + 1
            dist[:j, j] = dist[j, :j]
        return np.minimum(dist, max_len)

    def kinematic_chains(self, policy: str = "h_first") -> list[list[int]]:
        """Chains from a depth-first walk (spec B.6); at a branch the main child continues.

        ``h_first``: the highest-indexed child is the main one; ``l_first``: the lowest.
        Side branches start new chains that begin with the branching joint.
        """
        if policy not in ("h_first", "l_first"):
            raise ValueError(f"unknown chain policy {policy!r} (choose h_first or l_first)")
        chains: list[list[int]] = []
        stack: list[list[int]] = [[0]]
        while stack:
            chain = stack.pop()
            while True:
                kids = self.children[chain[-1]]
                if not kids:
                    break
                main = max(kids) if policy == "h_first" else min(kids)
                for k in sorted(kids, reverse=True):
                    if k != main:
                        stack.append([chain[-1], k])
                chain.append(main)
            chains.append(chain)
        return chains

    def foot_joints(self, all_joints: bool = False) -> list[int]:
        """Foot candidates by the name rule of spec G.4, plus all their descendants.

        ``all_joints`` (snakes) makes every joint a candidate.
        """
        if all_joints:
            return list(range(self.n_joints))
        feet: set[int] = set()
        for j, name in enumerate(self.names):
            if any(k in name.lower() for k in FOOT_KEYWORDS):
                feet.update(self.descendants(j))
        return sorted(feet)
