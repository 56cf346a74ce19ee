"""Our network, loss and diffusion steps against golden outputs of the released NMB code.

``python -m nmb_lightning.commands.conformance [golden.npz ...]`` prints, per quantity, the max
absolute error on real joints × real frames and the tolerance it is held to (the README's
Conformance table comes from here; ``tests/model/test_reference_conformance.py`` asserts it).
The golden files (``../shared/data/reference/``, or ``$NMB_SHARED_DATA/reference``) hold the
reference's weights, inputs and outputs; their README explains the layout (B, J=143, 13, T).

Rows without a tolerance are measured differences we keep on purpose: the reference couples
the spatial mask across the samples of a batch and gives every sample the first one's crop
offset; we compute each sample on its own (which the reference's batch-size-1 outputs match).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from ..blending.engine import BlendEngine
from ..blending.schedules import Schedule
from ..blending.timeline import Timeline
from ..data.collate import MotionBatch, Sample, collate_motion
from ..diffusion import NoiseSchedule, ddim_invert_step, ddim_step
from ..diffusion.losses import ROT, geodesic_loss, masked_mse
from ..model import MotionAutoencoder, build_model
from ..model.reference import from_reference, reference_config

VARIANTS = {
    "globpool": "nmb_reference_golden_globpool.npz",
    "vjoints": "nmb_reference_golden_vjoints.npz",
}
TOL = 1e-5  # the golden README's: 2 threads move the reference itself by up to 3e-6


@dataclass
class Check:
    """One compared quantity: max |ours − reference| over real entries, and its bound
    (``None``: a measured, documented difference, not a bound)."""

    name: str
    error: float
    tol: float | None
    note: str = ""

    @property
    def ok(self) -> bool:
        return self.tol is None or self.error <= self.tol


def golden_dir() -> Path:
    root = os.environ.get("NMB_SHARED_DATA")
    base = Path(root) if root else Path(__file__).resolve().parents[3] / "shared" / "data"
    return base / "reference"


class Golden:
    """A golden file read into our layout: (B, T, J, 13) motion, real joints only."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.z = np.load(self.path)
        self.state = {
            k[6:]: torch.from_numpy(self.z[k]) for k in self.z.files if k.startswith("param/")
        }
        self.config = reference_config(self.state)
        self.lengths = self.z["input/lengths"]
        self.n_joints = self.z["input/n_joints"]

    def net(self, **overrides) -> MotionAutoencoder:
        net = build_model(**{**self.config, **overrides})
        net.load_state_dict(from_reference(self.state, self.config))
        return net.eval()

    def motion(self, key: str, n_frames: int | None = None) -> torch.Tensor:
        """(B, J, 13, T) reference array → (B, T, J, 13), cropped to the batch's real extent."""
        a = self.z[key]
        n_t = n_frames or int(self.lengths.max())
        return torch.from_numpy(
            np.ascontiguousarray(np.transpose(a, (0, 3, 1, 2))[:, :n_t, : int(self.n_joints.max())])
        )

    def samples(self, prefix: str = "input/", motion: np.ndarray | None = None) -> list[Sample]:
        """Dataset-style samples from the golden skeleton inputs (``prefix`` picks the set)."""
        z = self.z
        n, lengths = z[prefix + "n_joints"], z[prefix + "lengths"]
        out = []
        for b in range(len(n)):
            j, t = int(n[b]), int(lengths[b])
            x = motion[b] if motion is not None else np.zeros((j, 13, t), np.float32)
            out.append(
                Sample(
                    motion=np.transpose(x[:j, :, :t], (2, 0, 1)),
                    rest=z[prefix + "tpos_first_frame"][b, :j],
                    names=z[prefix + "joints_names_embs"][b, :j],
                    mean=z[prefix + "mean"][b, :j],
                    std=z[prefix + "std"][b, :j],
                    relations=z[prefix + "joints_relations"][b, :j, :j].astype(np.int64),
                    distances=z[prefix + "graph_dist"][b, :j, :j].astype(np.int64),
                    crop_start=int(z[prefix + "crop_start_ind"][b]),
                    character=f"skeleton {b}",
                    clip=f"golden {b}",
                )
            )
        return out

    def batch(self, samples: list[Sample]) -> MotionBatch:
        return collate_motion(samples, 31, "self")  # the golden files' temporal window

    def real_error(self, ours, ref, lengths=None, n_joints=None) -> float:
        """max |ours − ref| over each sample's real frames and joints: motion (B, T, J, 13)."""
        ours, ref = np.asarray(ours), np.asarray(ref)
        lengths = self.lengths if lengths is None else lengths
        n_joints = self.n_joints if n_joints is None else n_joints
        return max(
            float(
                np.abs(
                    ours[b, : lengths[b], : n_joints[b]] - ref[b, : lengths[b], : n_joints[b]]
                ).max()
            )
            for b in range(len(lengths))
        )

    def code_error(self, ours, ref, lengths=None) -> float:
        """max |ours − ref| over each sample's rest-pose row and real frames: codes (B, T+1, d)."""
        ours, ref = np.asarray(ours), np.asarray(ref)
        lengths = self.lengths if lengths is None else lengths
        return max(
            float(np.abs(ours[b, : lengths[b] + 1] - ref[b, : lengths[b] + 1]).max())
            for b in range(len(lengths))
        )


def _codes(a: np.ndarray) -> np.ndarray:
    """Reference codes (T+1, B, [1, ]1, d) → (B, T+1, d)."""
    return np.ascontiguousarray(np.moveaxis(a.reshape(a.shape[0], a.shape[1], -1), 0, 1))


def run_checks(path: str | Path) -> list[Check]:
    """Every comparison of one golden file."""

    g = Golden(path)
    z = g.z
    net = g.net()
    checks = [
        Check(
            "parameters (count difference)",
            abs(
                sum(p.numel() for p in net.parameters()) - sum(v.numel() for v in g.state.values())
            ),
            0,
        )
    ]
    batch = g.batch(g.samples(motion=z["input/x0"]))
    cond = batch.condition()
    t_mask = z["derived/t_mask_after_gather_vars"][:, 0, 0]
    checks.append(
        Check(
            "temporal mask (entries differing)",
            float((batch.temporal_mask.numpy() != t_mask).sum()),
            0,
        )
    )
    with torch.no_grad():
        codes = net.encode(batch.motion, cond)
        x_t = g.motion("input/x_t") * batch.frame_mask[:, :, None, None]
        x0_hat = net(x_t, torch.from_numpy(z["input/timesteps"]), cond, codes)
        local = g.net(encoder_positions="local").encode(batch.motion, cond)
    checks += [
        Check(
            "encoder codes, per sample",
            g.code_error(codes, _codes(z["aux/encoder_per_sample"])),
            TOL,
        ),
        Check(
            "decoder x̂0, per sample", g.real_error(x0_hat, g.motion("aux/decoder_per_sample")), TOL
        ),
        Check(
            "encoder codes vs the reference's batched call",
            g.code_error(codes, _codes(z["output/encoder"])),
            None,
            "its spatial-mask batch coupling and first-sample crop offset",
        ),
        Check(
            "decoder x̂0 vs the reference's batched call",
            g.real_error(x0_hat, g.motion("output/decoder")),
            None,
            "the same two quirks",
        ),
        Check(
            "encoder codes with encoder_positions=local",
            g.code_error(local, _codes(z["aux/encoder_per_sample"])),
            None,
            "clip-local positions on a clip cropped at frame 7",
        ),
    ]
    # loss terms on the reference's own prediction; its loader has already added the 1e-6
    # that our loss adds to the raw std, hence eps = 0 on its std here
    ref_hat, x0 = g.motion("output/decoder"), batch.motion
    mean, std = torch.from_numpy(z["input/mean"]), torch.from_numpy(z["input/std"])
    n_j = x0.shape[2]
    scale, shift = std[:, None, :n_j, ROT], mean[:, None, :n_j, ROT]
    simple = masked_mse(x0, ref_hat, batch.frame_mask, batch.joint_mask)
    geo = geodesic_loss(
        x0[..., ROT] * scale + shift,
        ref_hat[..., ROT] * scale + shift,
        batch.frame_mask,
        batch.joint_mask,
    )
    for name, ours, key in (
        ("loss l_simple", simple, "l_simple"),
        ("loss geodesic", geo, "geodesic_loss"),
        ("loss total (λ_geo = 1)", simple + geo, "loss"),
    ):
        checks.append(
            Check(name, float((ours - torch.from_numpy(z[f"output/loss_{key}"])).abs().max()), TOL)
        )
    full = NoiseSchedule.cosine(100)
    sched = full.respaced(len(z["diffusion/ddim20_timestep_map"]))
    checks += [
        _schedule_check("schedule, 100 steps", full, z, "diffusion/"),
        _schedule_check("schedule, 20 steps", sched, z, "diffusion/ddim20_"),
        Check(
            "20-step timestep map (entries differing)",
            float((sched.timesteps != z["diffusion/ddim20_timestep_map"]).sum()),
            0,
        ),
    ]
    for name, key, idx, step, tol in (
        ("DDIM step (20 steps)", "ddim", "ddim_t", ddim_step, TOL),
        # x_{i+1} divides by √(1/ᾱ_i − 1) = 0.025 at i = 0: float32 rounding of x × 40
        ("DDIM inversion step (20 steps)", "ddim_invert", "ddim_invert_t", ddim_invert_step, 2e-5),
    ):
        x = g.motion(f"input/{key}_x")
        pred = g.motion(f"output/{key}_step_pred_xstart")
        ours = torch.cat(
            [
                step(x[b : b + 1], pred[b : b + 1], sched, int(z[f"input/{idx}"][b]))
                for b in range(len(x))
            ]
        )
        checks.append(Check(name, g.real_error(ours, g.motion(f"output/{key}_step")), tol))
        checks.append(
            Check(
                f"{name}: model time step (entries differing)",
                float((sched.timesteps[z[f"input/{idx}"]] != z[f"input/{idx}_original"]).sum()),
                0,
            )
        )
    checks += _mix_checks(g, net, BlendEngine(net))
    return checks


def _schedule_check(name: str, sched: NoiseSchedule, z, prefix: str) -> Check:
    a = sched.alphas_cumprod
    ours = {
        "betas": sched.betas,
        "alphas_cumprod": a,
        "alphas_cumprod_prev": sched.alphas_cumprod_prev,
        "alphas_cumprod_next": np.append(a[1:], 0.0),
        "sqrt_alphas_cumprod": np.sqrt(a),
        "sqrt_one_minus_alphas_cumprod": np.sqrt(1 - a),
        "sqrt_recip_alphas_cumprod": np.sqrt(1 / a),
        "sqrt_recipm1_alphas_cumprod": np.sqrt(1 / a - 1),
        # ours keeps the clipped variance (entry 0 = entry 1), the reference its log
        "posterior_log_variance_clipped": np.log(sched.posterior_variance),
    }
    return Check(
        name,
        max(float(np.abs(v - z[prefix + k]).max()) for k, v in ours.items()),
        1e-12,
        "float64 arrays",
    )


def _mix_checks(g: Golden, net: MotionAutoencoder, engine) -> list[Check]:
    """The blending call: α, semantic LERP on the output timeline, decoder on the mixed code."""

    z = g.z
    n_ref, n_tgt = (int(v) for v in z["input/mix_control_lengths"])
    n_out = int(z["input/mix_gen_lengths"][0])
    tl = Timeline(n_ref, n_tgt, n_ref + n_tgt - n_out, "cross")
    alpha = tl.alpha(Schedule("linear"))
    ref_codes = _codes(z["output/mix_encoder"][:, 0, 0])
    mixed = engine.mixed_codes(torch.from_numpy(ref_codes), tl, alpha, n_ref, n_tgt)
    want = _codes(z["output/mix_zsem"])
    controls = g.samples("input/mix_control_", z["input/mix_control_x"][0])
    for c in controls:
        c.crop_start = 0  # the engine encodes each control clip-locally (spec E.4)
    pair = g.batch(controls)
    gen = g.batch(g.samples("input/mix_gen_", z["input/mix_x_t"]))
    with torch.no_grad():
        codes = net.encode(pair.motion, pair.condition())
        dec = net(
            gen.motion, torch.from_numpy(z["input/mix_t"]), gen.condition(), torch.from_numpy(want)
        )
    lengths = np.array([n_ref, n_tgt])
    return [
        Check("blend α (linear ramp)", float(np.abs(alpha - z["input/mix_alpha"]).max()), 1e-7),
        Check(
            "blend: mixed code from the reference's codes",
            float((mixed - torch.from_numpy(want)).abs().max()),
            TOL,
        ),
        Check(
            "blend: decoder on the mixed code",
            g.real_error(
                dec,
                g.motion("output/mix_decoder", n_out),
                lengths=[n_out],
                n_joints=z["input/mix_gen_n_joints"],
            ),
            TOL,
        ),
        Check(
            "blend: control codes vs the reference's batched call",
            g.code_error(codes, ref_codes, lengths),
            None,
            "spatial-mask batch coupling of the two controls",
        ),
    ]


def format_table(results: dict[str, list[Check]]) -> str:
    names = list(results)
    lines = [
        "| quantity | " + " | ".join(names) + " | tolerance |",
        "|---|" + "---|" * len(names) + "---|",
    ]
    for i, c in enumerate(results[names[0]]):
        row = [f"{results[n][i].error:.2g}" for n in names]
        tol = "—" if c.tol is None else f"{c.tol:g}"
        note = f" ({c.note})" if c.note and c.tol is None else ""
        lines.append(f"| {c.name}{note} | " + " | ".join(row) + f" | {tol} |")
    return "\n".join(lines)
