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

As released (``LinghaoChan/Motion2Motion_codes``): the pyramid's scale is set by the longest
example (its coarsest level ``coarse_ratio`` x ``patch_size`` frames; the source and the other
examples at the same ratio, so a short source gets more, coarser levels); levels are
resampled with half-pixel centres, the first level's initialisation with aligned corners;
corresponded joints get the source's rotations, and the root's trajectory too only when the
root is corresponded (the derived correspondence names legs only, as the released mappings).

Where we differ: the channels are our 13 features per joint, z-scored with each character's
own statistics, not the released raw 6D rotations and root position; our rotation slot of a
joint holds its parent's local rotation (AnyTop's layout), so the projected rotations are
those of each corresponded joint's parent. ``channels="all"`` projects every channel of a
corresponded joint (this module's first version).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from ..data.cache import ClipRecord, MotionCache
from ..motion import Character

ROLES = ("r_hip", "l_hip", "r_shoulder", "l_shoulder")  # the cache's face-joint order


class CorrespondenceError(ValueError):
    """Two skeletons without a correspondence M2M can use."""


CHANNELS = ("rotations", "all")  # what the source may set on corresponded joints


@dataclass(frozen=True)
class M2MConfig:
    """The released code's defaults."""

    patch_size: int = 11
    # the longest example's coarsest level is coarse_ratio x patch_size frames; the source
    # (and every other example) is scaled by the same ratio, so a source shorter than the
    # longest example gets a coarser first level and more levels
    coarse_ratio: float = 5.0
    pyr_factor: float = 0.75
    num_steps: int = 3
    alpha: float = 0.01  # completeness vs. diversity of the patch matching
    matching_alpha: float = 0.85  # weight of corresponded channels in the patch distance
    noise_sigma: float = 10.0
    # what the source sets on corresponded joints: "rotations" (released: their rotation
    # channels, and the root's position and velocity when the root is corresponded) or
    # "all" (every channel of a corresponded joint, this module's first version)
    channels: str = "rotations"


def legs(rec: Character) -> dict[str, list[int]]:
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
    target: Character, source: Character, root: bool = False
) -> list[tuple[int, int]]:
    """(target joint, source joint) pairs: each leg the two skeletons share (left/right hip or
    shoulder down to the feet), joints matched by relative depth along the leg, and the roots
    when ``root`` (the released code's mappings name legs only: the root's trajectory then
    comes from the examples). Raises :class:`CorrespondenceError` when no leg is shared."""
    lt, ls = legs(target), legs(source)
    shared = [r for r in ROLES if r in lt and r in ls]
    if not shared:
        raise CorrespondenceError(
            f"{source.name} -> {target.name}: no leg correspondence (legs "
            f"{sorted(ls) or 'none'} vs {sorted(lt) or 'none'}); pass the joint pairs in a "
            "correspondence file"
        )
    pairs = [(0, 0)] if root else []
    for role in shared:
        t, s = lt[role], ls[role]
        for i, tj in enumerate(t):
            pairs.append((tj, s[round(i * (len(s) - 1) / max(len(t) - 1, 1))]))
    return list(dict.fromkeys(pairs))


def read_correspondence(
    path: str | Path, target: Character, source: Character
) -> list[tuple[int, int]]:
    """Manual pairs, ``{"pairs": [[target joint name, source joint name], ...]}``."""
    path = Path(path)
    try:
        pairs = json.loads(path.read_text())["pairs"]
        t_idx = {n: i for i, n in enumerate(target.names)}
        s_idx = {n: i for i, n in enumerate(source.names)}
        return [(t_idx[t], s_idx[s]) for t, s in pairs]
    except FileNotFoundError:
        raise CorrespondenceError(f"{path}: no such correspondence file") from None
    except KeyError as exc:
        raise CorrespondenceError(f"{path}: unknown joint or key {exc}") from None
    except (ValueError, TypeError) as exc:
        raise CorrespondenceError(f"{path}: not a correspondence file ({exc})") from None


def pyramid_lengths(final: int, ratio: float, pyr_factor: float) -> list[int]:
    """Level lengths, coarsest first: ``final`` x ``ratio`` frames (at least 1), each next
    level ``1 / pyr_factor`` longer (at least one frame), the last one ``final``."""
    lengths = [max(1, int(np.round(final * ratio)))]
    while lengths[-1] < final:
        nxt = int(np.round(lengths[-1] / pyr_factor))
        lengths.append(nxt if nxt > lengths[-1] else lengths[-1] + 1)
    lengths[-1] = final
    return lengths


def coarse_ratio(examples_frames: list[int], cfg: M2MConfig) -> float:
    """The pyramid's scale: the longest example's coarsest level is coarse_ratio x patch."""
    return cfg.patch_size * cfg.coarse_ratio / max(examples_frames)


def _resample(x: torch.Tensor, length: int, align_corners: bool = False) -> torch.Tensor:
    """(C, T) -> (C, length), linear (half-pixel centres, as the released code resamples
    its levels; its first level's initialisation uses ``align_corners``)."""
    if x.shape[-1] == length:
        return x
    return F.interpolate(x[None], size=length, mode="linear", align_corners=align_corners)[0]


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
    proj, mask = _projection(pairs, j_t, src.shape[0] // feat, feat, cfg.channels, dev)
    weight = cfg.matching_alpha * mask + (1 - cfg.matching_alpha) * (1 - mask)
    w = weight[:, None].expand(len(mask), p).reshape(-1)
    ratio = coarse_ratio([e.shape[1] for e in ex], cfg)
    lengths = pyramid_lengths(t_src, ratio, cfg.pyr_factor)
    # each example has its own pyramid at the same ratio, its last len(lengths) levels kept;
    # one with fewer levels joins from the first level on and drops out once it has none left
    ex_lengths = [pyramid_lengths(e.shape[1], ratio, cfg.pyr_factor)[-len(lengths) :] for e in ex]
    g = torch.Generator().manual_seed(seed)
    x = None
    for lvl, length in enumerate(lengths):
        level_ex = [
            _resample(e, n[lvl]) for e, n in zip(ex, ex_lengths, strict=True) if lvl < len(n)
        ]
        patches = [_patches(e, p) for e in level_ex if e.shape[1] >= p]
        if lvl == 0:
            x = _resample(torch.cat(level_ex, dim=1), length, align_corners=True)
            if cfg.noise_sigma > 0:
                noise = torch.randn(x.shape, generator=g, dtype=x.dtype).to(dev)
                x = torch.fmod(x + noise * cfg.noise_sigma, 1.0)
        else:
            x = _resample(x, length)
        x = proj @ _resample(src, length) + (1 - mask)[:, None] * x
        if length >= p and patches:  # nothing to match at a level shorter than a patch
            ys = torch.cat(patches)
            for _ in range(cfg.num_steps):
                x = _match(x, ys, w, cfg)
    return x.T.reshape(t_src, j_t, feat).cpu().numpy()


def _projection(
    pairs: list[tuple[int, int]], j_t: int, j_s: int, feat: int, channels: str, dev
) -> tuple[torch.Tensor, torch.Tensor]:
    """(target channels x source channels) 0/1 projection and the target channels it sets.
    ``rotations``: a pair's 6D rotation slot, and for the root pair its position and
    velocity too (what the released code sets: rotations, plus the root's trajectory when
    the root is corresponded); ``all``: every channel of a pair."""
    from ..motion.features import POS, ROT, VEL

    if channels not in CHANNELS:
        raise ValueError(f"M2M channels must be 'rotations' or 'all', got {channels!r}")
    proj = torch.zeros(j_t * feat, j_s * feat, dtype=torch.float64, device=dev)
    mask = torch.zeros(j_t * feat, dtype=torch.float64, device=dev)
    for tj, sj in pairs:
        if channels == "all":
            slots = list(range(feat))
        else:
            slots = list(range(ROT.start, ROT.stop))
            if tj == 0 and sj == 0:
                slots += [*range(POS.start, POS.stop), *range(VEL.start, VEL.stop)]
        for f in slots:
            proj[tj * feat + f, sj * feat + f] = 1.0
            mask[tj * feat + f] = 1.0
    return proj, mask


EXAMPLES = ("motion", "all", "others")


@dataclass(frozen=True)
class M2MSetup:
    """How the evaluation runs M2M (``evaluate``'s ``m2m.*``): the examples
    (:func:`example_stems`), the channels the source sets (:class:`M2MConfig`) and whether the
    derived correspondence pairs the roots. The defaults follow the released code."""

    examples: str = "motion"
    channels: str = "rotations"
    root: bool = False

    def __post_init__(self) -> None:
        if self.examples not in EXAMPLES:
            raise ValueError(f"m2m.examples must be one of {', '.join(EXAMPLES)}")
        if self.channels not in CHANNELS:
            raise ValueError("m2m.channels must be rotations or all")

    def run(
        self,
        cache: MotionCache,
        target: Character,
        source_features: np.ndarray,
        source: Character,
        source_clip: str,
        seed: int = 0,
        device: str | torch.device = "cpu",
    ) -> np.ndarray:
        """:func:`transfer` of one clip under this setup."""
        return transfer(
            cache,
            target,
            source_features,
            source,
            pairs=derive_correspondence(target, source, root=self.root),
            examples=example_stems(cache.clips[target.name], source_clip, self.examples),
            cfg=M2MConfig(channels=self.channels),
            seed=seed,
            device=device,
        )


def example_stems(clips: list[ClipRecord], source_clip: str, policy: str = "motion") -> list[str]:
    """Which of the target's ``clips`` M2M matches against. ``motion``: those of the source
    clip's action (walking for a walk, as the paper's Table C and the released demo retarget
    walking onto the target's walk), all of them when it has none; ``all``: every clip;
    ``others``: the clips of every other action (none that could stand in for a ground truth
    of this one)."""
    from .pairs import category

    if policy not in EXAMPLES:
        raise ValueError(f"m2m.examples must be one of {', '.join(EXAMPLES)}, got {policy!r}")
    stems = [c.stem for c in clips]
    if policy == "all":
        return stems
    want = category(Path(source_clip).stem)
    same = [c.stem for c in clips if category(Path(c.source).stem) == want]
    if policy == "motion":
        return same or stems
    others = [st for st in stems if st not in same]
    if not others:
        raise ValueError(f"every clip of the target is of {source_clip}'s action; no others")
    return others


def transfer(
    cache: MotionCache,
    target: Character,
    source_features: np.ndarray,
    source: Character,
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

    pairs = pairs or derive_correspondence(target, source)
    stems = examples or [c.stem for c in cache.clips[target.name]]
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
) -> tuple[np.ndarray, Character, list[tuple[int, int]]]:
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
        read_correspondence(correspondence, tgt_data, src_data)
        if correspondence
        else derive_correspondence(tgt_data, src_data)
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
    "M2MSetup",
    "derive_correspondence",
    "example_stems",
    "legs",
    "coarse_ratio",
    "m2m",
    "pyramid_lengths",
    "read_correspondence",
    "retarget",
    "transfer",
]
