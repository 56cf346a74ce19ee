"""Our network against the AnyTop reference on the same shapes, in one run (the anchor).

Rows: one denoising call of the paper architecture (H=128, L=4; 48 joints x 112 frames) and one
training step (batch 10 x 40 frames: loss, backward, AdamW), ours unpadded and padded to 143
joints (how the reference batches), and, when ``NMB_ANYTOP_DIR`` points at an AnyTop checkout
(its ``model/anytop.py``), the reference's own model class on the same inputs, unpadded and
padded. Random weights: speed does not depend on them. Each side runs in its own fresh
process, two threads (``NMB_BENCH_NET_THREADS``); ``quickstart`` is the main job's step.
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from pathlib import Path

from . import Result, in_fresh_process, register

JMAX = 143
ANYTOP_ENV = "NMB_ANYTOP_DIR"
CALL = (48, 112)  # joints, frames of the denoising call
STEP = (48, 40, 10)  # joints, frames, batch of the training step


def _ours(kind: str, what: str, pad_to: int | None, repeats: int, out) -> None:
    import torch

    from ..model import build_model
    from .network import _batch, _call_seconds, _threads, _train_step_seconds

    _threads()
    torch.manual_seed(0)
    if what == "call":
        net = build_model(384, kind=kind).eval()
        times, _ = _call_seconds(net, _batch(*CALL, 1, pad_to), repeats)
    else:
        net = build_model(384, kind=kind)
        j, f, b = STEP
        times = _train_step_seconds(net, _batch(j, f, b, pad_to), repeats)
    out.put(times)


def _reference_inputs(batch):
    """The reference's (x, y) from one of our batches: x (B, J, 13, T), masks as its collate."""
    import torch

    b, t, j = batch.motion.shape[:3]
    real = torch.arange(j + 1)[None] < (batch.n_joints[:, None] + 1)
    joints_mask = (real[:, :, None] & real[:, None, :]).float()[:, None, None]
    y = {
        "joints_mask": joints_mask,
        "mask": batch.temporal_mask.float()[:, None, None],
        "tpos_first_frame": batch.rest,
        "joints_names_embs": batch.names,
        "crop_start_ind": batch.crop_start,
        "graph_dist": batch.distances,
        "joints_relations": batch.relations,
    }
    return batch.motion.permute(0, 2, 3, 1).contiguous(), y


def _reference(anytop_dir: str, what: str, pad_to: int | None, repeats: int, out) -> None:
    import torch

    from .network import _batch, _threads

    _threads()
    sys.path.insert(0, anytop_dir)
    from model.anytop import AnyTop  # the reference's class, from the user's checkout

    torch.manual_seed(0)
    net = AnyTop(JMAX, 13, latent_dim=128, ff_size=1024, num_layers=4, num_heads=4, t5_out_dim=384)
    if what == "call":
        x, y = _reference_inputs(_batch(*CALL, 1, pad_to))
        t = torch.zeros(len(x), dtype=torch.long)
        net.eval()
        times = []
        with torch.no_grad():
            for k in range(repeats + 1):
                t0 = time.perf_counter()
                net(x, t, y=y)
                if k:
                    times.append(time.perf_counter() - t0)
    else:
        x, y = _reference_inputs(_batch(*STEP[:2], STEP[2], pad_to))
        t = torch.randint(0, 100, (len(x),))
        opt = torch.optim.AdamW(net.parameters(), lr=1e-4)
        net.train()
        times = []
        for k in range(repeats + 1):
            t0 = time.perf_counter()
            loss = torch.nn.functional.mse_loss(net(torch.randn_like(x), t, y=y), x)
            opt.zero_grad()
            loss.backward()
            opt.step()
            if k:
                times.append(time.perf_counter() - t0)
    out.put(times)


def anytop_dir() -> str | None:
    """The AnyTop checkout named by NMB_ANYTOP_DIR, checked; None when unset."""
    d = os.environ.get(ANYTOP_ENV)
    if not d:
        return None
    if not (Path(d) / "model" / "anytop.py").is_file():
        raise FileNotFoundError(f"{ANYTOP_ENV}={d}: no model/anytop.py there (an AnyTop checkout)")
    return d


@register("anchor")
def bench_anchor(repeats: int) -> list[Result]:
    ref_dir = anytop_dir()
    if ref_dir is None:
        print(
            f"anchor: {ANYTOP_ENV} is not set: the AnyTop reference rows are skipped "
            "(point it at an AnyTop checkout to time its model class beside ours)"
        )
    rows = []
    for what, n in (("call", max(repeats, 3)), ("step", min(max(repeats, 2), 3))):
        runs = {
            "ours": in_fresh_process(_ours, "nmb", what, None, n),
            "ours_padded": in_fresh_process(_ours, "nmb", what, JMAX, 1 if what == "step" else 3),
        }
        if what == "step":
            runs["ours_decoder_only"] = in_fresh_process(_ours, "anytop", what, None, n)
        if ref_dir is not None:
            runs["anytop"] = in_fresh_process(_reference, ref_dir, what, None, n)
            runs["anytop_padded"] = in_fresh_process(
                _reference, ref_dir, what, JMAX, 1 if what == "step" else 3
            )
        med = {k: statistics.median(v) for k, v in runs.items()}
        shape = (
            f"{CALL[0]} joints x {CALL[1]} frames, batch 1"
            if what == "call"
            else f"{STEP[0]} joints x {STEP[1]} frames, batch {STEP[2]}"
        )
        ratios = {"ours_padded": (med["ours_padded"] / med["ours"], "ours unpadded (x slower)")}
        if "anytop" in med:  # how many times faster than the reference's own code
            if what == "call":  # a step of ours also trains the encoder: no like-for-like ratio
                ratios["ours"] = (med["anytop"] / med["ours"], "the reference unpadded (x faster)")
            if "ours_decoder_only" in med:
                ratios["ours_decoder_only"] = (
                    med["anytop"] / med["ours_decoder_only"],
                    "the reference unpadded (x faster; the same decoder-only model)",
                )
            ratios["anytop_padded"] = (
                med["anytop_padded"] / med["ours"],
                "ours unpadded (x slower: the reference as it batches)",
            )
        for k, v in runs.items():
            ratio, compared = ratios.get(k, (None, None))
            who = (
                "encoder + decoder"
                if k.startswith("ours") and k != "ours_decoder_only"
                else ("decoder")
            )
            rows.append(
                Result(
                    "anchor",
                    f"{what}_{k}",
                    statistics.median(v),
                    min(v),
                    max(v),
                    "s",
                    False,
                    ratio=ratio,
                    compared_to=compared,
                    note=f"H=128 L=4, {shape}; " + (who if what == "step" else "one decoder call"),
                )
            )
    return rows
