"""Pairs per minute of the evaluation protocol, one pair per denoising call against batches.

The zoo's in-skeleton pairs (the protocol's ``ours_ddim`` method, 20 DDIM steps, export and all
four metrics included) with a random-weight model of the main job's size: generation speed
does not depend on the weights. Two threads (``NMB_BENCH_EVAL_THREADS``).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from . import Result, in_fresh_process, register

PAIRS = 16
STEPS = 20
BATCHES = (1, 8)


def _pairs_per_minute(cache_dir: str, batch_size: int, out) -> None:
    import os

    import torch

    from ..blending.engine import BlendEngine
    from ..data.cache import open_cache
    from ..evaluation import EvalConfig, Evaluator, evaluate_pairs, make_pairs
    from ..model import build_model
    from .train import QUICKSTART

    torch.set_num_threads(int(os.environ.get("NMB_BENCH_EVAL_THREADS", "2")))
    torch.manual_seed(0)
    cache = open_cache(cache_dir)
    pairs = make_pairs(cache, "in_skel")[:PAIRS]
    engine = BlendEngine(build_model(cache.embedding_dim, **QUICKSTART))
    ev = Evaluator(engine, cache, EvalConfig(steps=STEPS, batch_size=batch_size))
    for spec in {s.split("/")[0] for pair in pairs for s in pair}:
        ev.character(spec)  # ground-truth pools: the same one-off cost for both ways
    t0 = time.perf_counter()
    res = evaluate_pairs(ev, "in_skel", "ours_ddim", pairs)
    out.put((res["pairs"] / (time.perf_counter() - t0) * 60, res["pairs"]))


@register("evaluate")
def bench_evaluate(repeats: int) -> list[Result]:
    from ..data.preprocess import preprocess
    from ..zoo import ensure_zoo

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp) / "cache"
        preprocess(ensure_zoo(Path(tmp) / "data", 0), cache, embedder="zeros", progress=False)
        rates = {}
        for bs in BATCHES:
            runs = [in_fresh_process(_pairs_per_minute, str(cache), bs) for _ in range(repeats)]
            rates[bs] = sorted(r for r, _ in runs)
            n = runs[0][1]
        for bs, rs in rates.items():
            rows.append(
                Result(
                    "evaluate",
                    f"in_skel_batch{bs}",
                    rs[len(rs) // 2],
                    rs[0],
                    rs[-1],
                    "pairs/min",
                    True,
                    ratio=(rs[len(rs) // 2] / rates[1][len(rates[1]) // 2]) if bs != 1 else None,
                    compared_to="one pair per call" if bs != 1 else None,
                    note=(
                        f"{n} zoo in-skeleton pairs, ours_ddim, {STEPS} DDIM steps, export + "
                        "metrics included; d=64 L=2 random weights; target >= 3x one at a time"
                    ),
                )
            )
    return rows
