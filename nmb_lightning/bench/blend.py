"""Blend cost per stage (encode, inversion, sampling, export) for a ~48-joint, 112-frame
in-skeleton blend with the paper architecture (H=128, L=4; random weights: time does not depend
on them), at 100 steps and respaced to 20; export against the reference's 150-iteration IK."""

from __future__ import annotations

import os
import statistics
from pathlib import Path

import numpy as np

from . import Result, in_fresh_process, register, time_result

FRAMES_EACH, OVERLAP = 71, 30  # 71 + 71 - 30 = 112 output frames


def synthetic_pair(target_joints: int = 48):
    """Two clips (walk, run) of the zoo character nearest ``target_joints`` joints, as
    blending subjects with their own statistics and zero name embeddings."""
    from ..blending.subjects import Subject
    from ..data.stats import pooled_stats
    from ..motion import Character
    from ..zoo.generate import DEFAULT_CHARACTERS, build_rig, render
    from ..zoo.render import rest_motion

    rigs = [(s, build_rig(s)) for s in DEFAULT_CHARACTERS]
    spec, rig = min(rigs, key=lambda sr: abs(len(sr[1].names) - target_joints))
    rest = rest_motion(rig)
    ch = Character.from_rest_clip(rest, spec.name, list(rig.face_joints), group=spec.group)
    clips = [ch.process(render(spec, g, FRAMES_EACH + 1)) for g in ("Walk", "Run")]
    canon = clips[0][0]
    mean, std = pooled_stats([c[1] for c in clips])
    data = ch.replace(
        rest_features=ch.features(rest)[0].astype(np.float32),
        mean=mean.astype(np.float32),
        std=std.astype(np.float32),
        embeddings=np.zeros((ch.n_joints, 384), np.float32),
    )
    return [Subject(data, f, f"clip{k}", canon.frame_time) for k, (_, f) in enumerate(clips)]


def holden_ik_seconds(
    positions: np.ndarray, parents: np.ndarray, offsets: np.ndarray, iterations: int = 150
) -> float:
    """Time of the reference reconstruction's IK: 150 passes over the joints, each finding the
    rotation that turns the child bones onto the targets (spec E.9), vectorised over frames."""
    import time

    from ..motion import forward_kinematics

    t0 = time.perf_counter()
    n_f, n_j = positions.shape[:2]
    rot = np.broadcast_to(np.eye(3), (n_f, n_j, 3, 3)).copy()
    trans = np.repeat(offsets[None], n_f, 0)
    trans[:, 0] = positions[:, 0]
    kids = {j: [c for c in range(n_j) if parents[c] == j] for j in range(n_j)}
    for _ in range(iterations):
        for j in range(n_j):
            if not kids[j]:
                continue
            g_rot, g_pos = forward_kinematics(rot, trans, parents)
            c = kids[j][0]
            cur = g_pos[:, c] - g_pos[:, j]
            tgt = positions[:, c] - g_pos[:, j]
            inv = np.swapaxes(g_rot[:, j], -1, -2)
            a = (inv @ cur[..., None])[..., 0]
            b = (inv @ tgt[..., None])[..., 0]
            a /= np.linalg.norm(a, axis=-1, keepdims=True) + 1e-12
            b /= np.linalg.norm(b, axis=-1, keepdims=True) + 1e-12
            axis = np.cross(a, b)
            s = np.linalg.norm(axis, axis=-1, keepdims=True)
            ang = np.arctan2(s[..., 0], (a * b).sum(-1))
            axis = axis / (s + 1e-12)
            k = np.zeros((n_f, 3, 3))
            k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
            k = k - np.swapaxes(k, -1, -2)
            r = (
                np.eye(3)
                + np.sin(ang)[:, None, None] * k
                + (1 - np.cos(ang))[:, None, None] * (k @ k)
            )
            rot[:, j] = rot[:, j] @ r
    return time.perf_counter() - t0


@register("blend")
def bench_blend(repeats: int = 3) -> list[Result]:
    import time

    import torch

    from ..blending import BlendEngine, features_to_motion
    from ..model import build_model
    from ..motion import format_bvh

    threads = int(os.environ.get("NMB_BENCH_BLEND_THREADS", "2"))
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    ref, tgt = synthetic_pair()
    n_j = ref.character.n_joints
    net = build_model(384)
    engine = BlendEngine(net)
    rows: list[Result] = []
    note = f"{n_j} joints, {FRAMES_EACH}+{FRAMES_EACH}-{OVERLAP} frames, {threads} threads"
    for steps, reps in ((100, 1), (20, max(repeats, 1))):
        stages: dict[str, list[float]] = {
            "encode": [],
            "inversion": [],
            "sampling": [],
            "export": [],
            "total": [],
        }
        engine.blend(ref, tgt, overlap=OVERLAP, steps=2)  # warm-up
        for _ in range(reps):
            res = engine.blend(ref, tgt, overlap=OVERLAP, steps=steps)
            ex = features_to_motion(res.features[0], ref.character, frame_time=ref.frame_time)
            t0 = time.perf_counter()
            format_bvh(ex.motion)  # the BVH text: what writing the file costs beyond the disk
            export = ex.seconds + (time.perf_counter() - t0)
            for k in ("encode", "inversion", "sampling"):
                stages[k].append(res.timings[k])
            stages["export"].append(export)
            stages["total"].append(sum(res.timings.values()) + export)
        for k, v in stages.items():
            rows.append(
                time_result("blend", f"{steps}steps/{k}", v, note=note if k == "total" else "")
            )
    pos = ex.reconstruction.target_positions
    ref_ik = holden_ik_seconds(pos, ref.character.parents, ref.character.offsets)
    ours = statistics.median(stages["export"])
    rows.append(
        Result(
            "blend",
            "export_reference_ik150",
            ref_ik,
            ref_ik,
            ref_ik,
            "s",
            False,
            note="the reference's IK (150 passes), numpy, same frames",
        )
    )
    exp_row = next(r for r in rows if r.name == "20steps/export")
    exp_row.ratio, exp_row.compared_to = ref_ik / ours, "export_reference_ik150"
    rss = _peak_rss_gb(threads)
    rows.append(
        Result(
            "blend",
            "peak_rss",
            rss,
            rss,
            rss,
            "GB",
            False,
            note="a fresh process: build the model, one blend and its export; target <= 1.5 GB",
        )
    )
    return rows


def _blend_once(threads: int, out) -> None:
    import resource

    import torch

    from ..blending import BlendEngine, features_to_motion
    from ..model import build_model

    torch.set_num_threads(threads)
    torch.manual_seed(0)
    ref, tgt = synthetic_pair()
    # 20 respaced steps: each step frees its activations, so the peak does not grow with steps
    res = BlendEngine(build_model(384)).blend(ref, tgt, overlap=OVERLAP, steps=20)
    features_to_motion(res.features[0], ref.character, frame_time=ref.frame_time)
    out.put(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20)


def _peak_rss_gb(threads: int) -> float:
    return float(in_fresh_process(_blend_once, threads))


@register("shipped")
def bench_shipped(repeats: int = 3) -> list[Result]:
    """Issue 26's figure: a 20-step zoo blend (Wolf walk → run, overlap 30, the inference
    options of ``conf/blend.yaml``: keep_input, from_crossfade) with the shipped
    ``pretrained:zoo`` model, per stage and in all, and the same blend through the command in
    a fresh process (loading, cache, BVH and GIF included)."""
    import subprocess
    import sys
    import tempfile
    import time

    import torch

    from ..blending import features_to_motion, load_checkpoint, make_engine
    from ..blending.subjects import cached_subject

    threads = int(os.environ.get("NMB_BENCH_BLEND_THREADS", "2"))
    torch.set_num_threads(threads)
    model = load_checkpoint("pretrained:zoo")
    cache = model.open_cache(required=True)  # the zoo cache, built on first use
    ref, tgt = (cached_subject(cache, "Wolf", s) for s in ("Wolf___Walk_0", "Wolf___Run_0"))
    from omegaconf import OmegaConf

    from ..blending.pipeline import engine_options

    blend_conf = OmegaConf.load(Path(__file__).resolve().parents[1] / "conf" / "blend.yaml")
    engine = make_engine(model, **engine_options(blend_conf))  # what `blend` runs
    engine.blend(ref, tgt, overlap=OVERLAP, steps=2)  # warm-up
    model_s, export_s = [], []
    for _ in range(max(repeats, 1)):
        res = engine.blend(ref, tgt, overlap=OVERLAP, steps=20)
        t0 = time.perf_counter()
        features_to_motion(res.features[0], ref.character, frame_time=ref.frame_time)
        export_s.append(time.perf_counter() - t0)
        model_s.append(sum(res.timings.values()))
    note = f"Wolf walk->run, {ref.n_frames}+{tgt.n_frames}-{OVERLAP} frames, {threads} threads"
    rows = [
        time_result("shipped", "20steps/model", model_s, note=note),
        time_result("shipped", "20steps/export", export_s),
        time_result(
            "shipped",
            "20steps/total",
            [a + b for a, b in zip(model_s, export_s, strict=True)],
            note="target <= 15 s",
        ),
    ]
    with tempfile.TemporaryDirectory() as out:
        cmd = [
            sys.executable,
            "-m",
            "nmb_lightning.blend",
            "ckpt_path=pretrained:zoo",
            "ref=Wolf/Wolf___Walk_0",
            "tgt=Wolf/Wolf___Run_0",
            "steps=20",
            f"out_dir={out}",
        ]
        t0 = time.perf_counter()
        env = {**os.environ, "OMP_NUM_THREADS": str(threads)}
        subprocess.run(cmd, check=True, capture_output=True, timeout=900, env=env)
        wall = time.perf_counter() - t0
    rows.append(
        time_result(
            "shipped", "20steps/command", [wall], note="python -m nmb_lightning.blend, one run"
        )
    )
    return rows
