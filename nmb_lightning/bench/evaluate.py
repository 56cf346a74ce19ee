"""Pairs per minute of the evaluation protocol: the issue's one pair at a time against the
default (each clip inverted once for all its pairs and settings) and batches of pairs.

The zoo's in-skeleton pairs, then cross-skeleton pairs (the protocol's ``ours_ddim`` method, 20
DDIM steps, 5 repetitions for cross as ``evaluate``'s default, export and all four metrics
included), in one evaluator as ``evaluate`` runs them, with a random-weight model of the main
job's size: generation speed does not depend on the weights. Two threads
(``NMB_BENCH_EVAL_THREADS``).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from . import Result, in_fresh_process, register

PAIRS = {"in_skel": 16, "cross": 8}
STEPS = 20
# (name, pairs per call, reuse inversions): the first is the "one at a time"
WAYS = (("one_at_a_time", 1, False), ("default_cpu", 1, True), ("batch8", 8, True))


def _pairs_per_minute(cache_dir: str, batch_size: int, reuse: bool, out) -> None:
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
    lists = {
        "in_skel": make_pairs(cache, "in_skel")[: PAIRS["in_skel"]],
        "cross": make_pairs(cache, "x_skel")[: PAIRS["cross"]],
    }
    engine = BlendEngine(build_model(cache.embedding_dim, **QUICKSTART))
    cfg = EvalConfig(steps=STEPS, batch_size=batch_size, reuse_inversions=reuse)
    ev = Evaluator(engine, cache, cfg)
    for pairs in lists.values():
        for spec in {s.split("/")[0] for pair in pairs for s in pair}:
            ev.character(spec)  # ground-truth pools: the same one-off cost for every way
    rates, total, n = {}, 0.0, 0
    for setting, pairs in lists.items():
        t0 = time.perf_counter()
        res = evaluate_pairs(ev, setting, "ours_ddim", pairs)
        dt = time.perf_counter() - t0
        rates[setting] = res["pairs"] / dt * 60
        total, n = total + dt, n + res["pairs"]
    rates["both"] = n / total * 60
    out.put(rates)


@register("evaluate")
def bench_evaluate(repeats: int) -> list[Result]:
    from ..data.preprocess import preprocess
    from ..zoo import ensure_zoo

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp) / "cache"
        preprocess(ensure_zoo(Path(tmp) / "data", 0), cache, embedder="zeros", progress=False)
        runs = {
            name: [
                in_fresh_process(_pairs_per_minute, str(cache), bs, reuse) for _ in range(repeats)
            ]
            for name, bs, reuse in WAYS
        }
    base = WAYS[0][0]
    for name, bs, reuse in WAYS:
        for setting in ("in_skel", "cross", "both"):
            rs = sorted(r[setting] for r in runs[name])
            ref = sorted(r[setting] for r in runs[base])
            rows.append(
                Result(
                    "evaluate",
                    f"{setting}_{name}",
                    rs[len(rs) // 2],
                    rs[0],
                    rs[-1],
                    "pairs/min",
                    True,
                    ratio=rs[len(rs) // 2] / ref[len(ref) // 2] if name != base else None,
                    compared_to="one pair per call, own inversions" if name != base else None,
                    note=(
                        f"{PAIRS['in_skel']} in-skeleton then {PAIRS['cross']} cross pairs "
                        f"(5 repetitions), ours_ddim, {STEPS} DDIM steps, export + metrics; "
                        f"{bs} pair(s) per call, inversions {'reused' if reuse else 'per pair'}; "
                        "d=64 L=2 random weights; target >= 3x one at a time"
                    ),
                )
            )
    return rows
