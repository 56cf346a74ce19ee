"""Training-step throughput and peak memory of the paper architecture (H=128, L=4, batch 10 x 40
frames) on real Truebones and zoo batches, against the same step padded to 143 joints (how the
reference batches), with counted GFLOP/s against a plain matmul in the same process. Two
threads by default (``NMB_BENCH_TRAIN_THREADS``): the targets are for this 2-core machine.
The step is measured with the model config's default ``recompute_ffn`` and without it."""

from __future__ import annotations

import resource
import statistics
import tempfile
from pathlib import Path

from . import Result, in_fresh_process, register, time_result
from .motion import shared_data_dir

JMAX = 143


def _measure(cache_dir: str, padded: bool, repeats: int, recompute_ffn: bool, out) -> None:
    import contextlib
    import os
    import time

    import torch
    from torch.utils.flop_counter import FlopCounterMode

    from ..data.datamodule import MotionDataModule
    from ..lit import NMBLitModule
    from ..model import build_model
    from .network import matmul_gflops, pad_batch

    torch.set_num_threads(int(os.environ.get("NMB_BENCH_TRAIN_THREADS", "2")))
    torch.manual_seed(0)
    dm = MotionDataModule(raw_dir=None, cache_dir=cache_dir, embedder="zeros", batch_size=10)
    dm.setup()
    batches = []
    while len(batches) < repeats + 1:  # a small cache may hold fewer batches than that
        before = len(batches)
        for b in dm.train_dataloader():
            batches.append(pad_batch(b, JMAX) if padded else b)
            if len(batches) == repeats + 1:
                break
        if len(batches) == before:
            raise FileNotFoundError(f"{cache_dir}: too few clips for one batch of 10")
    module = NMBLitModule(
        build_model(dm.embedding_dim, recompute_ffn=recompute_ffn),
        optimizer=lambda params: torch.optim.AdamW(params, lr=1e-4),
    )
    opt = module.configure_optimizers()
    module.train()

    times, flops = [], 0.0
    for k, b in enumerate(batches):
        t0 = time.perf_counter()
        # the first step warms up and counts FLOPs; the timed ones run bare
        counter = FlopCounterMode(display=False) if k == 0 else contextlib.nullcontext()
        with counter:
            loss = module.losses(b)["loss"]
            opt.zero_grad()
            loss.backward()
            opt.step()
        if k == 0:
            flops = counter.get_total_flops()
        else:
            times.append(time.perf_counter() - t0)
    joints = statistics.mean(int(b.motion.shape[2]) for b in batches)
    out.put(
        (
            times,
            resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20,
            joints,
            float(flops),
            matmul_gflops(),
        )
    )


def _run(
    cache_dir: Path, padded: bool, repeats: int, recompute_ffn: bool = True
) -> tuple[list[float], float, float, float, float]:
    return in_fresh_process(_measure, str(cache_dir), padded, repeats, recompute_ffn)


@register("train")
def bench_train(repeats: int) -> list[Result]:
    from ..data.preprocess import preprocess
    from ..zoo import ensure_zoo

    repeats = max(2, min(repeats, 3))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        sources = {
            "truebones": shared_data_dir() / "truebones",
            "zoo": ensure_zoo(Path(tmp) / "data", 0),
        }
        for name, raw in sources.items():
            cache = Path(tmp) / f"cache_{name}"
            preprocess(raw, cache, embedder="zeros", progress=False, keep_bvh=False)
            ours, mem, joints, flops, limit = _run(cache, False, repeats)
            kept, mem_kept, _, flops_kept, limit_kept = _run(cache, False, repeats, False)
            padded, mem_pad, _, _, _ = _run(cache, True, 1)  # one timed padded step: ~1 min each
            t_ours, t_kept, t_pad = (statistics.median(t) for t in (ours, kept, padded))
            rows.append(
                _step(
                    f"step_{name}_keep_hidden",
                    kept,
                    t_kept / t_ours,
                    "recompute_ffn (the default)",
                    f"model.net.recompute_ffn=false: peak RSS {mem_kept:.2f} GB (default "
                    f"{mem:.2f} GB); {flops_kept / 1e9:.0f} GFLOP counted = "
                    f"{flops_kept / t_kept / 1e9:.0f} GFLOP/s "
                    f"({100 * flops_kept / t_kept / 1e9 / limit_kept:.0f}% "
                    "of matmul)",
                )
            )
            rows.append(
                _step(
                    f"step_{name}",
                    ours,
                    t_pad / t_ours,
                    f"padded to {JMAX} joints",
                    f"H=128 L=4, batch 10 x 40 frames, mean padded J {joints:.0f}, "
                    f"recompute_ffn; peak RSS {mem:.2f} GB (padded: {mem_pad:.2f} GB); padded "
                    f"step {t_pad:.1f} s; the model's "
                    f"{flops_kept / 1e9:.0f} GFLOP (the recomputed FFN matmul, "
                    f"{(flops - flops_kept) / 1e9:.0f} GFLOP more, not counted) = "
                    f"{flops_kept / t_ours / 1e9:.0f} GFLOP/s "
                    f"({100 * flops_kept / t_ours / 1e9 / limit:.0f}% of "
                    f"matmul); targets >= 45% of matmul, <= 4 GB",
                )
            )
    return rows


def _step(name: str, times: list[float], ratio: float, compared_to: str, note: str) -> Result:
    """A train-step row in steps/s from its step times."""
    return Result(
        "train",
        name,
        1 / statistics.median(times),
        1 / max(times),
        1 / min(times),
        "steps/s",
        True,
        ratio=ratio,
        compared_to=compared_to,
        note=note,
    )


QUICKSTART = dict(d=64, layers=2, heads=4, ffn=256)  # conf/experiment/quickstart.yaml


def _quickstart(cache_dir: str, repeats: int, out) -> None:
    import os
    import time

    import torch

    from ..data.datamodule import MotionDataModule
    from ..lit import NMBLitModule
    from ..model import build_model

    torch.set_num_threads(int(os.environ.get("NMB_BENCH_TRAIN_THREADS", "2")))
    torch.manual_seed(0)
    dm = MotionDataModule(
        raw_dir=None, cache_dir=cache_dir, embedder="zeros", batch_size=8, bucket=True
    )
    dm.setup()
    batches = []
    for b in dm.train_dataloader():
        batches.append(b)
        if len(batches) == 4:
            break

    def make_step(**net):
        torch.manual_seed(0)
        module = NMBLitModule(
            build_model(dm.embedding_dim, **QUICKSTART, **net),
            optimizer=lambda params: torch.optim.AdamW(params, lr=5e-4),
        )
        opt = module.configure_optimizers()
        module.train()

        def step(b) -> None:
            loss = module.losses(b)["loss"]
            opt.zero_grad()
            loss.backward()
            opt.step()

        return step

    # the recipe's step and experiment=zoo_fast's (no dropout), interleaved pass by pass
    steps = {"default": make_step(), "dropout0": make_step(dropout=0.0)}
    for step in steps.values():
        for b in batches[:2]:  # warm-up
            step(b)
    times: dict[str, list[float]] = {k: [] for k in steps}
    for _ in range(repeats):  # the same four batches each pass: passes are comparable
        for k, step in steps.items():
            t0 = time.perf_counter()
            for b in batches:
                step(b)
            times[k].append((time.perf_counter() - t0) / len(batches))
    joints = [int(b.motion.shape[2]) for b in batches]
    mem = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    out.put((times, mem, joints, *_step_limits(steps["default"], batches)))


MATMULS = ("aten::mm", "aten::bmm", "aten::addmm", "aten::baddbmm", "aten::addbmm")


def _step_limits(step, batches) -> tuple[float, float, float]:
    """(counted FLOP of a step, the matmul kernels' share of its op time, a plain matmul's
    GFLOP/s): the step's distance from this machine's limit, and how much of it fusing or
    removing everything that is not a matmul could win at most."""
    from torch.profiler import ProfilerActivity, profile
    from torch.utils.flop_counter import FlopCounterMode

    from .network import matmul_gflops

    counter = FlopCounterMode(display=False)
    with counter:
        for b in batches:
            step(b)
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for b in batches:
            step(b)
    ops = prof.key_averages()
    total = sum(e.self_cpu_time_total for e in ops)
    mm = sum(e.self_cpu_time_total for e in ops if e.key in MATMULS)
    return counter.get_total_flops() / len(batches), mm / total, matmul_gflops()


@register("quickstart")
def bench_quickstart(repeats: int) -> list[Result]:
    """The main job's training step (conf/experiment/quickstart.yaml: d=64, L=2, batch 8 x 40
    zoo frames, joint-count buckets), the mean over four fixed batches, two threads."""
    from ..data.preprocess import preprocess
    from ..zoo import ensure_zoo

    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp) / "cache"
        preprocess(ensure_zoo(Path(tmp) / "data", 0), cache, embedder="zeros", progress=False)
        times, mem, joints, flops, mm_share, limit = in_fresh_process(
            _quickstart, str(cache), max(repeats, 3)
        )
    r = time_result(
        "quickstart",
        "train_step",
        times["default"],
        note=(
            f"d=64 L=2 ffn=256, batch 8 x 40 frames, batches of {joints} joints; peak RSS "
            f"{mem:.2f} GB; target <= 0.5 s"
        ),
    )
    r0 = time_result(
        "quickstart",
        "train_step_dropout0",
        times["dropout0"],
        note="the same step without dropout (experiment=zoo_fast), timed pass by pass beside it",
    )
    r0.ratio, r0.compared_to = r.median / r0.median, "train_step"
    rate = flops / r.median / 1e9
    share = Result(
        "quickstart",
        "train_step_matmul_share",
        100 * rate / limit,
        100 * rate / limit,
        100 * rate / limit,
        "% of matmul",
        True,
        note=(
            f"{flops / 1e9:.1f} GFLOP counted a step = {rate:.1f} GFLOP/s against a plain "
            f"matmul's {limit:.1f}; matmul kernels {100 * mm_share:.0f} % of the step's op "
            f"time, so without faster matmuls no change to the rest can make the step more "
            f"than {1 / mm_share:.2f}x faster"
        ),
    )
    return [r, r0, share]
