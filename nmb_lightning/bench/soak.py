"""A long session's memory (issue 30): ``n`` blends of mixed skeletons (in-skeleton and cross
pairs of the zoo) in one process through the engine the add-on and evaluation use, with the
inversion cache on and bounded. Peak RSS after the first 20 blends against after all of them,
and the cache's size against its bound. Random weights of the main job's size: memory does not
depend on the weights."""

from __future__ import annotations

import tempfile
from pathlib import Path

from . import Result, in_fresh_process, register

BLENDS = 200
WARM = 20
STEPS = 5
CACHE_BOUND = 64


def _rss_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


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
    pairs = make_pairs(cache, "in_skel", n_per_skel=5) + make_pairs(cache, "x_skel", n_per_skel=5)
    engine = BlendEngine(build_model(cache.embedding_dim, **QUICKSTART), keep_input=True)
    engine.inversions = InversionCache(CACHE_BOUND)
    rss = []
    for k in range(blends):
        r, t = pairs[k % len(pairs)]
        ref, tgt = (cached_subject(cache, *s.split("/", 1), source=s) for s in (r, t))
        # a fresh crop start each round: new clips for the cache, as a user's session brings
        start = (k // len(pairs)) % 8
        ref = crop(ref, (start, ref.n_frames))
        engine.blend(ref, tgt, overlap=20, steps=STEPS, seed=k)
        rss.append(_rss_mb())
    out.put(
        {
            "rss_warm": rss[WARM - 1],
            "rss_end": rss[-1],
            "cache_entries": len(engine.inversions),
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
        f"round), {STEPS} DDIM steps, keep_input, inversion cache bound {CACHE_BOUND}; "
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
            "inversion_cache_entries",
            got["cache_entries"],
            got["cache_entries"],
            got["cache_entries"],
            "clips",
            False,
            note=f"bound {CACHE_BOUND}",
        ),
    ]
