"""Benchmarks: ``python -m nmb_lightning.bench <name> [<name> ...]`` or ``all``.

Each benchmark module registers functions returning :class:`Result` rows; the runner prints one
table (median, min, max over repeated runs, unit, and the ratio to a comparison measured in the
same run where one exists) and writes ``reports/bench/<date>-<machine>.json``. Timings are never
asserted in unit tests.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

REGISTRY: dict[str, Callable[[int], list[Result]]] = {}


@dataclass
class Result:
    """One measured figure. ``higher_is_better`` tells how to read ``ratio``."""

    bench: str
    name: str
    median: float
    min: float
    max: float
    unit: str
    higher_is_better: bool = True
    ratio: float | None = None
    compared_to: str | None = None
    note: str = ""

    def as_dict(self) -> dict:
        return asdict(self)


def register(name: str):
    def deco(fn: Callable[[int], list[Result]]):
        REGISTRY[name] = fn
        return fn

    return deco


def repeat(fn: Callable[[], object], repeats: int, warmup: int = 1) -> list[float]:
    """Wall-clock seconds of ``fn`` over ``repeats`` runs after ``warmup`` untimed ones."""
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def rate_result(
    bench: str, name: str, amount: float, unit: str, seconds: list[float], note: str = ""
) -> Result:
    """Throughput (``amount`` per second) from repeated timings."""
    rates = [amount / s for s in seconds]
    return Result(
        bench, name, statistics.median(rates), min(rates), max(rates), unit, True, note=note
    )


def time_result(
    bench: str, name: str, seconds: list[float], scale: float = 1.0, unit: str = "s", note: str = ""
) -> Result:
    vals = [s * scale for s in seconds]
    return Result(
        bench, name, statistics.median(vals), min(vals), max(vals), unit, False, note=note
    )


def in_fresh_process(target, *args, timeout: float = 900):
    """Run ``target(*args, queue)`` in a spawned process and return what it puts on the queue:
    that process's peak RSS is the measurement's own."""
    import multiprocessing as mp
    import queue
    import time

    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=target, args=(*args, q))
    p.start()
    deadline = time.monotonic() + timeout
    try:
        while True:  # a child that dies (its traceback is on stderr) fails the benchmark now
            try:
                return q.get(timeout=1.0)
            except queue.Empty:
                if not p.is_alive():
                    raise RuntimeError(
                        f"benchmark process {target.__name__} exited with code {p.exitcode} "
                        "before reporting (its error is above)"
                    ) from None
                if time.monotonic() > deadline:
                    raise TimeoutError(
                        f"benchmark process {target.__name__}: {timeout} s"
                    ) from None
    finally:
        p.join(timeout=60)
