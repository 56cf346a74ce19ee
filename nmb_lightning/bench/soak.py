"""A long session's memory (issue 30): ``n`` blends of mixed skeletons (in-skeleton and cross
pairs of the zoo) in one process through the engine the add-on and evaluation use, with the
inversion cache on and bounded (in entries and in bytes: with ``keep_input`` an entry is a
clip's whole inversion trajectory, and a cache bounded by entries alone grew by ~100 MB while
it filled, which was this benchmark's growth). The pairs are gone through in passes (the crop
shifted each pass, so every pass brings new clips to the cache): the resident memory after the
first pass against after the last is what a leak would grow; the peak after the first 20
blends against the end is the issue's figure (it also grows when a later pair is simply
larger). Random weights of the main job's size: memory does not depend on the weights."""

from __future__ import annotations

import tempfile
from pathlib import Path

from . import Result, in_fresh_process, register

BLENDS = 200
WARM = 20
PAIRS = 40  # per pass: 5 passes of 40 pairs
STEPS = 5
CACHE_BOUND = 64
CACHE_MB = 32  # keep_input entries hold whole trajectories: the bytes bind first


def _rss_mb() -> float:
    """Peak resident memory of this process so far."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _current_mb() -> float:
    """Resident memory now (Linux /proc; the peak elsewhere)."""
    try:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
    except OSError:
        return _rss_mb()
    import os

    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def soak(cache_dir: str, blends: int, out) -> None:
    import torch

    from ..blending.engine import BlendEngine, InversionCache
    from ..blending.subjects import cached_subject, crop
    from ..data.cache import open_cache
    from ..evaluation import make_pairs
    from ..model import build_model
    from .train import QUICKSTART

    torch.manual_seed(0)
    cache = open_cache(cache_dir)
    both = zip(
        make_pairs(cache, "in_skel", n_per_skel=3),
        make_pairs(cache, "x_skel", n_per_skel=3),
        strict=False,  # as many of each as the shorter list
    )
    pairs = [p for two in both for p in two][:PAIRS]  # in-skeleton and cross, interleaved
    engine = BlendEngine(build_model(cache.embedding_dim, **QUICKSTART), keep_input=True)
    engine.inversions = InversionCache(CACHE_BOUND, max_mb=CACHE_MB)
    rss, current = [], {}
    for k in range(blends):
        r, t = pairs[k % len(pairs)]
        ref, tgt = (cached_subject(cache, *s.split("/", 1), source=s) for s in (r, t))
        # a fresh crop start each round: new clips for the cache, as a user's session brings
        start = (k // len(pairs)) % 8
        ref = crop(ref, (start, ref.n_frames))
        engine.blend(ref, tgt, overlap=20, steps=STEPS, seed=k)
        rss.append(_rss_mb())
        if (k + 1) % len(pairs) == 0:
            current[(k + 1) // len(pairs)] = _current_mb()
    out.put(
        {
            "rss_warm": rss[WARM - 1],
            "rss_end": rss[-1],
            "current_first_pass": current[1],
            "current_last_pass": current[max(current)],
            "passes": max(current),
            "cache_entries": len(engine.inversions),
            "cache_mb": engine.inversions.bytes / 2**20,
            "pairs": len(pairs),
        }
    )


@register("soak")
def bench_soak(repeats: int) -> list[Result]:
    from ..data.preprocess import preprocess
    from ..zoo import ensure_zoo

    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp) / "cache"
        preprocess(ensure_zoo(Path(tmp) / "data", 0), cache, embedder="zeros", progress=False)
        got = in_fresh_process(soak, str(cache), BLENDS, timeout=3600)
    growth = got["rss_end"] / got["rss_warm"] - 1
    note = (
        f"{BLENDS} blends ({got['pairs']} zoo pairs, in-skeleton and cross, crop shifted each "
        f"round), {STEPS} DDIM steps, keep_input, inversion cache bound {CACHE_BOUND} "
        f"entries / {CACHE_MB} MB ({got['cache_mb']:.0f} MB held at the end); "
        "target: growth <= 10 % after the first 20"
    )
    return [
        Result(
            "soak",
            "peak_rss_after_20",
            got["rss_warm"],
            got["rss_warm"],
            got["rss_warm"],
            "MB",
            False,
            note=note,
        ),
        Result(
            "soak",
            "peak_rss_after_all",
            got["rss_end"],
            got["rss_end"],
            got["rss_end"],
            "MB",
            False,
            ratio=1 + growth,
            compared_to="after 20 blends",
        ),
        Result(
            "soak",
            "resident_after_first_pass",
            got["current_first_pass"],
            got["current_first_pass"],
            got["current_first_pass"],
            "MB",
            False,
            note=f"{got['pairs']} pairs a pass",
        ),
        Result(
            "soak",
            "resident_after_last_pass",
            got["current_last_pass"],
            got["current_last_pass"],
            got["current_last_pass"],
            "MB",
            False,
            ratio=got["current_last_pass"] / got["current_first_pass"],
            compared_to=f"after pass 1 of {got['passes']}",
        ),
        Result(
            "soak",
            "inversion_cache_entries",
            got["cache_entries"],
            got["cache_entries"],
            got["cache_entries"],
            "clips",
            False,
            note=f"bound {CACHE_BOUND}",
        ),
    ]
