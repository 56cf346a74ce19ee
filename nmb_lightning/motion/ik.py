"""Inverse kinematics in torch: joint rotations that put a skeleton's joints on given positions.

The reference reconstruction (spec E.9) runs Holden's iterative IK for up to 150 passes over
the tree; it dominates a blend's runtime. Here each joint is solved once, parents first, one
*depth level* at a time and batched over frames:

* the joint's position is where its (already solved) parent puts it;
* a joint with one child gets the minimal rotation ("swing") that turns its bone toward the
  target child position, applied on top of a reference rotation;
* a joint with several children gets the rotation that best aligns all its child bones at
  once (weighted Kabsch/SVD), pulled slightly toward the reference where the children alone
  leave it undetermined (e.g. collinear children);
* a joint without children keeps the reference rotation.

The reference rotation is the parent's (local identity, as the reference IK's start) or the
given initial rotations (``hybrid`` reconstruction: predicted rotations corrected toward
predicted positions). Each bone aims from between its parent's target and *solved* positions
(:func:`_aim`), so direction errors do not accumulate and the drift from the targets'
bone-length mismatch is corrected a quarter at every bone.
An optional Adam refinement on 6D parameters polishes the result (``refine_steps``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import torch

from .skeleton import depth_levels

MIN_BONE = 1e-9
REACH = 0.25  # see _aim
KABSCH_PRIOR = 1e-4  # weight of the pull toward the reference rotation, relative to the bones


def skew(v: torch.Tensor) -> torch.Tensor:
    """(..., 3) -> (..., 3, 3) cross-product matrices."""
    z = torch.zeros_like(v[..., 0])
    x, y, w = v.unbind(-1)
    return torch.stack(
        [torch.stack([z, -w, y], -1), torch.stack([w, z, -x], -1), torch.stack([-y, x, z], -1)], -2
    )


def swing(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Minimal rotations (..., 3, 3) taking unit vectors ``a`` onto unit vectors ``b``; a half
    turn about an axis perpendicular to ``a`` when they are opposite."""
    v = torch.cross(a, b, dim=-1)
    c = (a * b).sum(-1)
    k = skew(v)
    eye = torch.eye(3, dtype=a.dtype, device=a.device).expand_as(k)
    opposite = c < -1 + 1e-7
    r = eye + k + (k @ k) / (1 + c).clamp(min=1e-7)[..., None, None]
    if bool(opposite.any()):
        helper = torch.where(
            a[..., :1].abs() < 0.9,
            torch.tensor([1.0, 0, 0], dtype=a.dtype),
            torch.tensor([0, 1.0, 0], dtype=a.dtype),
        )
        u = torch.nn.functional.normalize(torch.cross(a, helper, dim=-1), dim=-1)
        half = 2 * u[..., :, None] * u[..., None, :] - eye
        r = torch.where(opposite[..., None, None], half, r)
    return r


def kabsch(h: torch.Tensor) -> torch.Tensor:
    """Rotations R (..., 3, 3) maximising tr(R H) for H = Σ w a bᵀ (so R a ≈ b)."""
    u, _, vh = torch.linalg.svd(h)
    v = vh.transpose(-1, -2)
    d = torch.sign(torch.linalg.det(v @ u.transpose(-1, -2)))
    d = torch.where(d == 0, torch.ones_like(d), d)
    fix = torch.ones(*h.shape[:-2], 3, dtype=h.dtype, device=h.device)
    fix[..., 2] = d
    return (v * fix[..., None, :]) @ u.transpose(-1, -2)


@dataclass(frozen=True)
class _Level:
    joints: np.ndarray  # joints at this depth
    parents: np.ndarray  # their parents
    single: np.ndarray  # positions (in ``joints``) of joints with exactly one usable child
    single_child: np.ndarray
    multi: np.ndarray  # positions of joints with several usable children
    pair_slot: np.ndarray  # for each (multi joint, child) pair: index into ``multi``
    pair_joint: np.ndarray
    pair_child: np.ndarray


@lru_cache(maxsize=256)
def _plan(parents: tuple[int, ...], usable: tuple[bool, ...]) -> tuple[_Level, ...]:
    par = np.asarray(parents, dtype=np.int64)
    kids: dict[int, list[int]] = {j: [] for j in range(len(par))}
    for c in range(1, len(par)):
        if usable[c]:
            kids[int(par[c])].append(c)
    out = []
    for lv in depth_levels(par):
        lv = np.asarray(lv, dtype=np.int64)
        single = [k for k, j in enumerate(lv) if len(kids[int(j)]) == 1]
        multi = [k for k, j in enumerate(lv) if len(kids[int(j)]) > 1]
        slot, pj, pc = [], [], []
        for s, k in enumerate(multi):
            for c in kids[int(lv[k])]:
                slot.append(s)
                pj.append(int(lv[k]))
                pc.append(c)
        out.append(
            _Level(
                lv,
                par[lv],
                np.asarray(single, dtype=np.int64),
                np.asarray([kids[int(lv[k])][0] for k in single], dtype=np.int64),
                np.asarray(multi, dtype=np.int64),
                np.asarray(slot, dtype=np.int64),
                np.asarray(pj, dtype=np.int64),
                np.asarray(pc, dtype=np.int64),
            )
        )
    return tuple(out)


def solve_ik(
    targets: torch.Tensor,
    parents: np.ndarray | list[int],
    offsets: torch.Tensor | np.ndarray,
    init_global: torch.Tensor | None = None,
    refine_steps: int = 0,
    refine_lr: float = 1e-2,
    reach: float = REACH,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Global rotations (F, J, 3, 3) and the positions (F, J, 3) they produce.

    ``targets``: positions (F, J, 3); ``offsets``: rest bone vectors (J, 3) in the frame where
    identity rotations give the rest pose; ``init_global``: reference global rotations
    (F, J, 3, 3), default local identity. The root is placed on its target. ``reach``: how
    far each bone corrects its solved start's drift (see :func:`_aim`; 1 aims it straight
    at its target end, 0 along its target direction).
    """
    dt = targets.dtype
    off = torch.as_tensor(np.asarray(offsets), dtype=dt, device=targets.device)
    n_f, n_j = targets.shape[:2]
    par = tuple(int(p) for p in parents)
    lengths = off.norm(dim=-1)
    usable = tuple(bool(x) for x in (lengths > MIN_BONE).tolist())
    unit = off / lengths.clamp(min=MIN_BONE)[:, None]
    g = torch.empty(n_f, n_j, 3, 3, dtype=dt, device=targets.device)
    x = torch.empty(n_f, n_j, 3, dtype=dt, device=targets.device)
    eye = torch.eye(3, dtype=dt, device=targets.device)
    for depth, lv in enumerate(_plan(par, usable)):
        js = torch.as_tensor(lv.joints)
        if depth == 0:
            x[:, js] = targets[:, js]
            ref = init_global[:, js] if init_global is not None else eye.expand(n_f, len(js), 3, 3)
        else:
            ps = torch.as_tensor(lv.parents)
            gp = g[:, ps]
            x[:, js] = x[:, ps] + (gp @ off[js][..., None])[..., 0]
            ref = init_global[:, js] if init_global is not None else gp
        rot = ref.clone()
        if len(lv.single):
            s, c = torch.as_tensor(lv.single), torch.as_tensor(lv.single_child)
            a = (ref[:, s] @ unit[c][..., None])[..., 0]
            b = _aim(targets[:, c], targets[:, js[s]], x[:, js[s]], reach)
            rot[:, s] = swing(a, b) @ ref[:, s]
        if len(lv.multi):
            m = torch.as_tensor(lv.multi)
            slot, pj, pc = (
                torch.as_tensor(v) for v in (lv.pair_slot, lv.pair_joint, lv.pair_child)
            )
            ref_m = ref[:, m]
            a = (ref_m[:, slot] @ unit[pc][..., None])[..., 0]
            b = _aim(targets[:, pc], targets[:, pj], x[:, pj], reach)
            w = lengths[pc][None, :, None, None]
            h = torch.zeros(n_f, len(m), 3, 3, dtype=dt, device=targets.device)
            h.index_add_(1, slot, w * a[..., :, None] * b[..., None, :])
            wsum = torch.zeros(len(m), dtype=dt).index_add_(0, slot, lengths[pc])
            h = h + KABSCH_PRIOR * wsum[None, :, None, None] * eye
            rot[:, m] = kabsch(h) @ ref_m
        g[:, js] = rot
    if refine_steps <= 0:
        return g, x  # the solve placed every joint from its solved parent: x is FK of g
    g = _refine(g, targets, par, off, refine_steps, refine_lr)
    return g, global_positions(g, targets[:, 0], par, off)


def _aim(
    end: torch.Tensor, start: torch.Tensor, solved: torch.Tensor, reach: float
) -> torch.Tensor:
    """The direction a bone is turned to: towards its target ``end`` from the point ``reach``
    of the way from its target ``start`` to its ``solved`` start. Aiming from the solved
    start itself (reach 1) puts each joint nearest its target, but where bone lengths of the
    targets and the skeleton disagree the drift builds up along a long chain of short bones (a
    snake's spine) until a solved start passes its bone's target end and the bone flips
    between frames; reach 0.25 corrects a quarter of the drift at every bone instead, so it
    stays near four times one bone's length error and changes smoothly with the targets
    (measured in reports/pretrained/README.md)."""
    src = start + reach * (solved - start) if reach != 1.0 else solved
    return torch.nn.functional.normalize(end - src, dim=-1, eps=1e-12)


def global_positions(
    g: torch.Tensor, root: torch.Tensor, parents: tuple[int, ...] | list[int], offsets: torch.Tensor
) -> torch.Tensor:
    """Joint positions (F, J, 3) of global rotations ``g`` with the root at ``root`` (F, 3)."""
    par = tuple(int(p) for p in parents)
    x = torch.empty(*g.shape[:-2], 3, dtype=g.dtype, device=g.device)
    x[:, 0] = root
    for lv in depth_levels(np.asarray(par))[1:]:
        js = torch.as_tensor(np.asarray(lv))
        ps = torch.as_tensor(np.asarray(par)[lv])
        x[:, js] = x[:, ps] + (g[:, ps] @ offsets[js][..., None])[..., 0]
    return x


def _refine(
    g: torch.Tensor,
    targets: torch.Tensor,
    parents: tuple[int, ...],
    offsets: torch.Tensor,
    steps: int,
    lr: float,
) -> torch.Tensor:
    """A few Adam steps on the 6D parameters of the global rotations toward the targets."""
    import roma

    def rotations(p: torch.Tensor) -> torch.Tensor:
        return roma.special_gramschmidt(p.reshape(*g.shape[:-2], 2, 3).transpose(-1, -2))

    p6 = g[..., :, :2].transpose(-1, -2).reshape(*g.shape[:-2], 6).clone().requires_grad_(True)
    opt = torch.optim.Adam([p6], lr=lr)
    with torch.enable_grad():
        for _ in range(steps):
            err = global_positions(rotations(p6), targets[:, 0], parents, offsets) - targets
            loss = err.square().sum(-1).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
    with torch.no_grad():
        return rotations(p6)


def local_from_global(g: torch.Tensor, parents: np.ndarray | list[int]) -> torch.Tensor:
    """Local rotations (F, J, 3, 3): Gₚᵀ Gⱼ, the root's own global rotation for row 0."""
    par = torch.as_tensor(np.asarray(parents, dtype=np.int64))
    local = g.clone()
    local[:, 1:] = g[:, par[1:]].transpose(-1, -2) @ g[:, 1:]
    return local


__all__ = ["global_positions", "kabsch", "local_from_global", "solve_ik", "swing"]
