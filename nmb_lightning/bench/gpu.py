"""``python -m nmb_lightning.bench gpu``: the train-step and blend benchmarks on a CUDA GPU.

For a machine with a GPU and PyTorch already installed; finishes in a few minutes. Rows: the
paper-architecture train step (batch 10 × 40 frames, 48 joints) in fp32 and with bf16
autocast, one denoising call, and a full 100-step in-skeleton blend (112 output frames) and its
20-step respaced version, each timed with CUDA synchronisation. ``NMB_BENCH_GPU_COMPILE=1``
adds ``torch.compile`` rows (compile time excluded, reported in the note). Targets: blend
<= 1 s at 100 steps, train step <= 25 ms.
"""

from __future__ import annotations

import os
import time

from . import Result, register, time_result


def _sync() -> None:
    import torch

    torch.cuda.synchronize()


def _timed(fn, repeats: int, warmup: int = 2) -> list[float]:
    for _ in range(warmup):
        fn()
    _sync()
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        _sync()
        out.append(time.perf_counter() - t0)
    return out


@register("gpu")
def bench_gpu(repeats: int) -> list[Result]:
    import torch

    if not torch.cuda.is_available():
        raise FileNotFoundError("no CUDA device: the gpu benchmark needs one")
    from ..blending import BlendEngine
    from ..lit import NMBLitModule
    from ..model import build_model
    from .blend import OVERLAP, synthetic_pair
    from .network import _batch

    dev = torch.device("cuda")
    name = torch.cuda.get_device_name(0)
    torch.backends.cuda.matmul.allow_tf32 = True
    torch.backends.cudnn.allow_tf32 = True
    rows: list[Result] = []
    batch = _batch(48, 40, batch=10)
    for k, v in vars(batch).items():
        if isinstance(v, torch.Tensor):
            setattr(batch, k, v.to(dev))
    module = NMBLitModule(
        build_model(384), optimizer=lambda params: torch.optim.AdamW(params, lr=1e-4)
    ).to(dev)
    opt = module.configure_optimizers()
    module.train()
    for precision in ("fp32", "bf16"):

        def step(precision=precision):
            with torch.autocast("cuda", dtype=torch.bfloat16, enabled=precision == "bf16"):
                loss = module.losses(batch)["loss"]
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()

        torch.cuda.reset_peak_memory_stats()
        ts = _timed(step, max(repeats, 10))
        mem = torch.cuda.max_memory_allocated() / 2**30
        rows.append(
            time_result(
                "gpu",
                f"train_step_{precision}",
                ts,
                1e3,
                "ms",
                note=(
                    f"{name}; H=128 L=4, batch 10 x 40 x 48 joints; peak {mem:.2f} GiB; "
                    "target <= 25 ms"
                ),
            )
        )

    ref, tgt = synthetic_pair()
    net = build_model(384).to(dev).eval()
    engine = BlendEngine(net, device=dev)
    for steps in (100, 20):
        for precision in ("fp32", "bf16"):

            def blend(steps=steps, precision=precision):
                with torch.autocast("cuda", dtype=torch.bfloat16, enabled=precision == "bf16"):
                    engine.blend(ref, tgt, overlap=OVERLAP, steps=steps)

            ts = _timed(blend, max(repeats, 3), warmup=1)
            rows.append(
                time_result(
                    "gpu",
                    f"blend_{steps}steps_{precision}",
                    ts,
                    note=(
                        f"{ref.character.n_joints} joints, 112 output frames "
                        "(inversion of ref + tgt and sampling)"
                        + ("; target <= 1 s" if steps == 100 else "")
                    ),
                )
            )
    if os.environ.get("NMB_BENCH_GPU_COMPILE") == "1":
        t0 = time.perf_counter()
        engine.net = torch.compile(net, dynamic=False)
        engine.blend(ref, tgt, overlap=OVERLAP, steps=2)
        compile_s = time.perf_counter() - t0
        ts = _timed(lambda: engine.blend(ref, tgt, overlap=OVERLAP, steps=100), 3, warmup=1)
        rows.append(
            time_result(
                "gpu",
                "blend_100steps_compiled",
                ts,
                note=(f"torch.compile (compile {compile_s:.0f} s, excluded)"),
            )
        )
    med = {r.name: r.median for r in rows}
    for r in rows:
        if r.name.endswith("_bf16"):
            base = med[r.name.replace("_bf16", "_fp32")]
            r.ratio, r.compared_to = base / r.median, "fp32"
    return rows


__all__ = ["bench_gpu"]
