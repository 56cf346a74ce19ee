"""Motion2Motion (M2M), the paper's training-free retargeting baseline, written from its
description: cross-topology transfer as coarse-to-fine patch-based motion matching against
example motions of the target character, guided by a sparse joint correspondence.

The synthesis runs on a temporal pyramid (the coarsest level ``coarse_ratio`` x ``patch_size``
frames, each next level ``1 / pyr_factor`` longer, the last one the source's length). It starts
from the examples resampled to the coarse length plus noise (``noise_sigma``, wrapped into
(-1, 1) as the released code does); at every level the corresponded joints' channels are set
from the source, then ``num_steps`` rounds of patch nearest-neighbour matching replace every
``patch_size``-frame patch by its nearest example patch (distances weighted ``matching_alpha``
on corresponded channels and ``1 - matching_alpha`` elsewhere, normalised for completeness by
``alpha`` + each example patch's best distance) and overlapping patches are averaged.

Our choices where the description leaves room: the channels are our 13 features per joint,
z-scored with each character's own statistics (so a source joint's channels project onto a
target joint of another scale), and every channel of a corresponded joint is projected.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch
import torch.nn.functional as F

from ..data.cache import CharacterRecord, MotionCache

if TYPE_CHECKING:
    from ..blending.subjects import CharacterConditions

ROLES = ("r_hip", "l_hip", "r_shoulder", "l_shoulder")  # the cache's face-joint order


class CorrespondenceError(ValueError):
    """Two skeletons without a correspondence M2M can use."""


@dataclass(frozen=True)
class M2MConfig:
    """The released code's defaults."""

    patch_size: int = 11
    coarse_ratio: float = 5.0  # coarse level length = coarse_ratio x patch_size frames
    pyr_factor: float = 0.75
    num_steps: int = 3
    alpha: float = 0.01  # completeness vs. diversity of the patch matching
    matching_alpha: float = 0.85  # weight of corresponded channels in the patch distance
    noise_sigma: float = 10.0


def legs(rec: CharacterRecord) -> dict[str, list[int]]:
    """Role -> the joints from that hip/shoulder face joint down to the last foot joint of its
    kinematic chain; roles without a foot below them (arms, a snake's spine) are absent, and
    a face joint that stands for two roles (a bird's thighs for its missing shoulders) counts
    for the first only."""
    feet = set(rec.foot_joints)
    out, seen = {}, set()
    for role, j in zip(ROLES, rec.face_joints, strict=True):
        if j in seen:
            continue
        seen.add(j)
        chain = next((c for c in rec.kinematic_chains if j in c), None)
        if chain is None:
            continue
        tail = chain[chain.index(j) :]
        last = max((i for i, x in enumerate(tail) if x in feet), default=-1)
        if last >= 1:
            out[role] = [int(x) for x in tail[: last + 1]]
    return out


def derive_correspondence(
    target: CharacterRecord, source: CharacterRecord
) -> list[tuple[int, int]]:
    """(target joint, source joint) pairs: the roots, and each leg the two skeletons share
    (left/right hip or shoulder down to the feet), joints matched by relative depth along the
    leg. Raises :class:`CorrespondenceError` when no leg is shared."""
    lt, ls = legs(target), legs(source)
    shared = [r for r in ROLES if r in lt and r in ls]
    if not shared:
        raise CorrespondenceError(
            f"{source.name} -> {target.name}: no leg correspondence (legs "
            f"{sorted(ls) or 'none'} vs {sorted(lt) or 'none'}); pass the joint pairs in a "
            "correspondence file"
        )
    pairs = [(0, 0)]
    for role in shared:
        t, s = lt[role], ls[role]
        for i, tj in enumerate(t):
            pairs.append((tj, s[round(i * (len(s) - 1) / max(len(t) - 1, 1))]))
    return list(dict.fromkeys(pairs))


def read_correspondence(
    path: str | Path, target: CharacterRecord, source: CharacterRecord
) -> list[tuple[int, int]]:
    """Manual pairs, ``{"pairs": [[target joint name, source joint name], ...]}``."""
    path = Path(path)
    try:
        pairs = json.loads(path.read_text())["pairs"]
        t_idx = {n: i for i, n in enumerate(target.joint_names)}
        s_idx = {n: i for i, n in enumerate(source.joint_names)}
        return [(t_idx[t], s_idx[s]) for t, s in pairs]
    except FileNotFoundError:
        raise CorrespondenceError(f"{path}: no such correspondence file") from None
    except KeyError as exc:
        raise CorrespondenceError(f"{path}: unknown joint or key {exc}") from None
    except (ValueError, TypeError) as exc:
        raise CorrespondenceError(f"{path}: not a correspondence file ({exc})") from None


def pyramid_lengths(final: int, cfg: M2MConfig) -> list[int]:
    coarse = min(final, max(cfg.patch_size, round(cfg.coarse_ratio * cfg.patch_size)))
    lengths = [coarse]
    while lengths[-1] < final:
        nxt = round(lengths[-1] / cfg.pyr_factor)
        lengths.append(max(nxt, lengths[-1] + 1))
    lengths[-1] = final
    return lengths


def _resample(x: torch.Tensor, length: int) -> torch.Tensor:
    """(C, T) -> (C, length), linear."""
    if x.shape[-1] == length:
        return x
    return F.interpolate(x[None], size=length, mode="linear", align_corners=True)[0]


def _patches(x: torch.Tensor, p: int) -> torch.Tensor:
    """(C, T) -> (T - p + 1, C * p)."""
    return x.unfold(1, p, 1).permute(1, 0, 2).reshape(x.shape[1] - p + 1, -1)


def _fold(patches: torch.Tensor, channels: int, length: int, p: int) -> torch.Tensor:
    """Average of overlapping patches (N, C * p) -> (C, length)."""
    cols = patches.reshape(-1, channels, p).permute(1, 2, 0).reshape(1, channels * p, -1)
    out = F.fold(cols, (1, length), kernel_size=(1, p))[0, :, 0]
    ones = F.fold(torch.ones_like(cols), (1, length), kernel_size=(1, p))[0, :, 0]
    return out / ones


def _match(x: torch.Tensor, ys: torch.Tensor, w: torch.Tensor, cfg: M2MConfig) -> torch.Tensor:
    """One round of patch matching and blending of ``x`` (C, T) against example patches."""
    p = cfg.patch_size
    xp = _patches(x, p) * w
    yw = ys * w
    d = torch.cdist(xp, yw).square() / xp.shape[1]
    d = d / (cfg.alpha + d.min(dim=0, keepdim=True).values)  # completeness
    return _fold(ys[d.argmin(dim=1)], x.shape[0], x.shape[1], p)


def m2m(
    source: np.ndarray,
    examples: list[np.ndarray],
    pairs: list[tuple[int, int]],
    cfg: M2MConfig | None = None,
    seed: int = 0,
    device: str | torch.device = "cpu",
) -> np.ndarray:
    """Transfer ``source`` (T, J_s, 13), z-scored with its character's statistics, onto the
    target character of ``examples`` (each (T_k, J_t, 13), z-scored with the target's); returns
    (T, J_t, 13) in the target's z-scores. ``pairs``: (target joint, source joint)."""
    cfg = cfg or M2MConfig()
    p = cfg.patch_size
    t_src, j_t = len(source), examples[0].shape[1]
    feat = examples[0].shape[2]
    if t_src < p:
        raise ValueError(f"the source has {t_src} frames; M2M needs at least {p} (patch size)")
    dev = torch.device(device)
    ex = [
        torch.from_numpy(np.ascontiguousarray(e, dtype=np.float64)).reshape(len(e), -1).T.to(dev)
        for e in examples
        if len(e) >= p
    ]
    if not ex:
        raise ValueError(f"no example clip of at least {p} frames")
    src = torch.from_numpy(np.ascontiguousarray(source, dtype=np.float64)).reshape(t_src, -1).T
    src = src.to(dev)
    channels = j_t * feat
    proj = torch.zeros(channels, src.shape[0], dtype=torch.float64, device=dev)
    mask = torch.zeros(channels, dtype=torch.float64, device=dev)
    for tj, sj in pairs:
        for f in range(feat):
            proj[tj * feat + f, sj * feat + f] = 1.0
            mask[tj * feat + f] = 1.0
    weight = cfg.matching_alpha * mask + (1 - cfg.matching_alpha) * (1 - mask)
    w = weight[:, None].expand(channels, p).reshape(-1)
    lengths = pyramid_lengths(t_src, cfg)
    g = torch.Generator().manual_seed(seed)
    x = None
    for lvl, length in enumerate(lengths):
        frac = length / t_src  # the examples at this level's time scale
        level_ex = [_resample(e, max(p, round(e.shape[1] * frac))) for e in ex]
        ys = torch.cat([_patches(e, p) for e in level_ex])
        if lvl == 0:
            x = _resample(torch.cat(level_ex, dim=1), length)
            if cfg.noise_sigma > 0:
                noise = torch.randn(x.shape, generator=g, dtype=x.dtype).to(dev)
                x = torch.fmod(x + noise * cfg.noise_sigma, 1.0)
        else:
            x = _resample(x, length)
        s = _resample(src, length)
        x = proj @ s + (1 - mask)[:, None] * x
        for _ in range(cfg.num_steps):
            x = _match(x, ys, w, cfg)
    return x.T.reshape(t_src, j_t, feat).cpu().numpy()


def transfer(
    cache: MotionCache,
    target: CharacterConditions,
    source_features: np.ndarray,
    source: CharacterConditions,
    *,
    pairs: list[tuple[int, int]] | None = None,
    examples: list[str] | None = None,
    cfg: M2MConfig | None = None,
    seed: int = 0,
    device: str | torch.device = "cpu",
) -> np.ndarray:
    """M2M of un-normalised ``source_features`` (T, J_s, 13) of ``source`` onto ``target``,
    whose cached clips (or ``examples``, stems) are the examples; the legs' correspondence
    unless ``pairs`` are given. Returns the target's un-normalised features (T, J_t, 13)."""
    from ..data.stats import denormalize, normalize

    pairs = pairs or derive_correspondence(target.record, source.record)
    stems = examples or [c.stem for c in target.record.clips]
    ex = [
        normalize(cache.load_clip(target.name, st).astype(np.float64), target.mean, target.std)
        for st in stems
    ]
    x = normalize(np.asarray(source_features, np.float64), source.mean, source.std)
    return denormalize(m2m(x, ex, pairs, cfg, seed, device), target.mean, target.std)


def retarget(
    cache: MotionCache,
    source: str,
    target: str,
    *,
    examples: list[str] | None = None,
    correspondence: str | Path | None = None,
    cfg: M2MConfig | None = None,
    seed: int = 0,
) -> tuple[np.ndarray, CharacterConditions, list[tuple[int, int]]]:
    """M2M of the cached clip ``source`` (``Character/stem``) onto the character ``target``,
    its cached clips (or ``examples``, stems) as the examples. Returns the target's features
    (T, J_t, 13), its conditions and the correspondence used."""
    from ..blending.subjects import character_data, find_cached_clip

    hit = find_cached_clip(cache, source)
    if hit is None:
        raise ValueError(f"{source}: not a cached clip of {cache.root} (Character/stem)")
    if target not in cache.characters:
        raise ValueError(f"{target}: not a character of {cache.root}")
    src_data = character_data(cache, hit[0])
    tgt_data = character_data(cache, target)
    pairs = (
        read_correspondence(correspondence, tgt_data.record, src_data.record)
        if correspondence
        else derive_correspondence(tgt_data.record, src_data.record)
    )
    feats = transfer(
        cache,
        tgt_data,
        cache.load_clip(*hit),
        src_data,
        pairs=pairs,
        examples=examples,
        cfg=cfg,
        seed=seed,
    )
    return feats, tgt_data, pairs


__all__ = [
    "CorrespondenceError",
    "M2MConfig",
    "derive_correspondence",
    "legs",
    "m2m",
    "pyramid_lengths",
    "read_correspondence",
    "retarget",
    "transfer",
]
