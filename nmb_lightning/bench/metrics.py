"""Proximity (patched nearest neighbour) cost: one 30-frame transition against a 30-clip pool,
the evaluation's inner loop (spec F.3); target <= 50 ms per pair on this CPU."""

from __future__ import annotations

import numpy as np

from . import Result, register, repeat, time_result


@register("metrics")
def bench_metrics(repeats: int) -> list[Result]:
    from ..metrics import fid, jerk, proximity

    rng = np.random.default_rng(0)
    d = 3 * 47  # a 48-joint character without its root
    pool = [np.cumsum(rng.normal(size=(int(n), d)), 0) for n in rng.integers(40, 200, 30)]
    query = np.cumsum(rng.normal(size=(30, d)), 0)
    frames = sum(len(p) for p in pool)
    prox = repeat(lambda: proximity(query, pool), repeats)
    codes_a, codes_b = rng.normal(size=(150, 128)), rng.normal(size=(120, 128))
    f = repeat(lambda: fid(codes_a, codes_b), repeats)
    j = repeat(lambda: [jerk(p) for p in pool], repeats)
    return [
        time_result(
            "metrics",
            "proximity_per_pair",
            prox,
            1e3,
            "ms",
            note=f"30-frame query, 30-clip pool ({frames} frames), 48 joints; target <= 50 ms",
        ),
        time_result("metrics", "fid_per_pair", f, 1e3, "ms", note="150 vs 120 codes, d=128"),
        time_result("metrics", "jerk_pool", j, 1e3, "ms", note="30 clips"),
    ]
