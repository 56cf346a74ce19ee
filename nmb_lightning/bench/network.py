"""The network itself: one denoising call (112 frames) against the same call padded to 143
joints and against a plain matmul's GFLOP/s, and how cost grows with joints and frames.

FLOPs come from ``torch.utils.flop_counter`` (matmuls and attention; elementwise work is not
counted), so "achieved GFLOP/s" is counted-FLOPs per second of wall time.
"""

from __future__ import annotations

import os
import statistics
import time

import numpy as np

from . import Result, register, time_result

JMAX = 143
JOINTS = (8, 24, 48, 96, 143)
FRAMES = (40, 112, 240)


def pad_batch(batch, n_joints: int):
    """The same batch with joints padded to ``n_joints`` (masks false, std 1)."""
    import torch.nn.functional as F

    extra = n_joints - batch.motion.shape[2]
    if extra <= 0:
        return batch
    p = lambda t, *pad, v=0: F.pad(t, pad, value=v)  # noqa: E731
    return type(batch)(
        p(batch.motion, 0, 0, 0, extra),
        p(batch.rest, 0, 0, 0, extra),
        p(batch.names, 0, 0, 0, extra),
        p(batch.relations, 0, extra, 0, extra),
        p(batch.distances, 0, extra, 0, extra),
        p(batch.mean, 0, 0, 0, extra),
        p(batch.std, 0, 0, 0, extra, v=1.0),
        p(batch.joint_mask, 0, extra),
        batch.frame_mask,
        batch.lengths,
        batch.n_joints,
        batch.crop_start,
        batch.temporal_mask,
        batch.characters,
        batch.clips,
    )


def _threads() -> int:
    import torch

    n = int(os.environ.get("NMB_BENCH_NET_THREADS", "2"))
    torch.set_num_threads(n)
    return n


def _chain_skeleton(n_joints: int) -> dict:
    """A synthetic tree of ``n_joints`` (a spine with legs every few joints): shapes and codes
    like a creature's, no data needed."""
    from ..motion.skeleton import Skeleton

    parents = [-1] + [max(0, j - 1) if j % 4 else max(0, j - 4) for j in range(1, n_joints)]
    offsets = np.tile([0.0, 0.1, 0.05], (n_joints, 1))
    sk = Skeleton(tuple(f"j{j}" for j in range(n_joints)), np.array(parents), offsets)
    return {
        "relations": sk.relations().astype(np.int64),
        "distances": sk.distances().astype(np.int64),
    }


def _batch(n_joints: int, n_frames: int, batch: int = 1, pad_to: int | None = None):
    from ..data.collate import Sample, collate_motion

    rng = np.random.default_rng(0)
    sk = _chain_skeleton(n_joints)
    samples = [
        Sample(
            motion=rng.normal(size=(n_frames, n_joints, 13)).astype(np.float32),
            rest=rng.normal(size=(n_joints, 13)).astype(np.float32),
            names=np.zeros((n_joints, 384), np.float32),
            mean=np.zeros((n_joints, 13), np.float32),
            std=np.ones((n_joints, 13), np.float32),
            **sk,
            character="bench",
            clip="bench",
        )
        for _ in range(batch)
    ]
    b = collate_motion(samples)
    if pad_to:
        b = pad_batch(b, pad_to)
    return b


def _call_seconds(net, batch, repeats: int) -> tuple[list[float], float]:
    import torch
    from torch.utils.flop_counter import FlopCounterMode

    cond = batch.condition()
    z = torch.randn(len(batch), batch.motion.shape[1] + 1, net.decoder.d)
    t = torch.zeros(len(batch), dtype=torch.long)
    with torch.no_grad():
        with FlopCounterMode(display=False) as fc:
            net(batch.motion, t, cond, z)
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            net(batch.motion, t, cond, z)
            times.append(time.perf_counter() - t0)
    return times, float(fc.get_total_flops())


def _train_step_seconds(net, batch, repeats: int) -> list[float]:
    """Loss, backward and AdamW step of the whole autoencoder (encoder + decoder) on ``batch``."""
    import torch

    from ..lit import NMBLitModule

    module = NMBLitModule(net, optimizer=lambda params: torch.optim.AdamW(params, lr=1e-4))
    opt = module.configure_optimizers()
    module.train()
    times = []
    for k in range(repeats + 1):  # the first one warms up
        t0 = time.perf_counter()
        loss = module.losses(batch)["loss"]
        opt.zero_grad()
        loss.backward()
        opt.step()
        if k:
            times.append(time.perf_counter() - t0)
    return times


def matmul_gflops(repeats: int = 10) -> float:
    """GFLOP/s of a (5,000 × 128) @ (128 × 1,024) matmul: this machine's practical limit for
    the network's shapes."""
    import torch

    a, w = torch.randn(5000, 128), torch.randn(128, 1024)
    for _ in range(3):
        a @ w
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        a @ w
        ts.append(time.perf_counter() - t0)
    return 2 * 5000 * 128 * 1024 / statistics.median(ts) / 1e9


@register("denoise")
def bench_denoise(repeats: int) -> list[Result]:
    """One decoder call of the paper architecture, 48 joints × 112 frames, vs padded to 143."""
    from ..model import build_model

    threads = _threads()
    net = build_model(384).eval()
    ours, flops = _call_seconds(net, _batch(48, 112), max(repeats, 3))
    padded, flops_pad = _call_seconds(net, _batch(48, 112, pad_to=JMAX), 3)
    limit = matmul_gflops()
    med = statistics.median(ours)
    r = time_result(
        "denoise",
        "call_48j_112f",
        ours,
        note=(
            f"{flops / 1e9:.1f} GFLOP counted, {flops / med / 1e9:.0f} GFLOP/s = "
            f"{100 * flops / med / 1e9 / limit:.0f}% of matmul ({limit:.0f} GFLOP/s); padded call "
            f"{statistics.median(padded):.2f} s ({flops_pad / 1e9:.1f} GFLOP); {threads} threads; "
            "targets >= 8x padded, >= 60% of matmul"
        ),
    )
    r.ratio, r.compared_to = statistics.median(padded) / med, f"padded to {JMAX} joints"
    return [
        r,
        Result(
            "denoise",
            "matmul_limit",
            limit,
            limit,
            limit,
            "GFLOP/s",
            True,
            note="(5000x128)@(128x1024) fp32",
        ),
    ]


def _fit(xs, ts) -> float:
    return float(np.polyfit(np.log(xs), np.log(ts), 1)[0])


@register("growth")
def bench_growth(repeats: int) -> list[Result]:
    """Denoising-call (the blend's unit of work) and train-step time against joints and frames,
    with the fitted exponents."""
    from ..model import build_model

    _threads()
    net = build_model(384).eval()
    grid = {}
    for j in JOINTS:
        for f in FRAMES:
            grid[j, f] = statistics.median(_call_seconds(net, _batch(j, f), 2)[0])
    rows = _train_growth()
    for f in FRAMES:
        ts = [grid[j, f] for j in JOINTS]
        slope = _fit(JOINTS, ts)
        rows.append(
            Result(
                "growth",
                f"joints_at_{f}f",
                slope,
                slope,
                slope,
                "exponent",
                False,
                note="call s at J="
                + ", ".join(f"{j}: {t:.3f}" for j, t in zip(JOINTS, ts, strict=True)),
            )
        )
    for j in (24, 48, 143):
        ts = [grid[j, f] for f in FRAMES]
        slope = _fit(FRAMES, ts)
        rows.append(
            Result(
                "growth",
                f"frames_at_{j}j",
                slope,
                slope,
                slope,
                "exponent",
                False,
                note="call s at T="
                + ", ".join(f"{f}: {t:.3f}" for f, t in zip(FRAMES, ts, strict=True)),
            )
        )
    return rows


TRAIN_BATCH = 1  # samples per growth step: the exponents, not the absolute time, are the point


def _train_growth() -> list[Result]:
    """Train-step time (batch of 2, paper architecture) against joints at 40 frames and against
    frames at 48 joints."""
    import torch

    from ..model import build_model

    torch.manual_seed(0)
    net = build_model(384)
    at_40 = [
        statistics.median(_train_step_seconds(net, _batch(j, 40, TRAIN_BATCH), 1)) for j in JOINTS
    ]
    at_48 = [
        statistics.median(_train_step_seconds(net, _batch(48, f, TRAIN_BATCH), 1)) for f in FRAMES
    ]
    rows = []
    for name, xs, ts, axis in (
        ("train_joints_at_40f", JOINTS, at_40, "J"),
        ("train_frames_at_48j", FRAMES, at_48, "T"),
    ):
        slope = _fit(xs, ts)
        rows.append(
            Result(
                "growth",
                name,
                slope,
                slope,
                slope,
                "exponent",
                False,
                note=f"train step s (batch {TRAIN_BATCH}) at {axis}="
                + ", ".join(f"{x}: {t:.3f}" for x, t in zip(xs, ts, strict=True)),
            )
        )
    return rows


@register("dropout")
def bench_dropout(repeats: int) -> list[Result]:
    """The training dropout on a quickstart FFN activation (8, 41, 35, 1024): our mask from
    64-bit random words against one random byte per element (the previous mask) and torch's."""
    import torch

    from ..model.dropout import fast_dropout
    from . import repeat

    n = _threads()
    x = torch.randn(8, 41, 35, 1024)

    def per_byte():
        drop = torch.empty(x.shape, dtype=torch.uint8).random_() < 26
        return x.masked_fill(drop, 0.0) * (256.0 / 230)

    runs = {
        "ours": lambda: fast_dropout(x, 0.1, True),
        "per_byte_mask": per_byte,
        "torch": lambda: torch.nn.functional.dropout(x, 0.1, True),
    }
    note = f"(8, 41, 35, 1024) float32, {n} threads"
    return [
        time_result("dropout", k, repeat(f, repeats), 1000.0, "ms", note) for k, f in runs.items()
    ]
