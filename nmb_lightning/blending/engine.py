"""Blending and retargeting with a trained NMB model (spec E.2-E.7).

Every stage works on batches: ref and tgt are encoded and DDIM-inverted together, and the
repetitions of a stochastic blend are sampled as one batch.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import torch

from ..data.collate import MotionBatch, collate_motion
from ..data.stats import denormalize
from ..diffusion import NoiseSchedule
from ..diffusion.samplers import ddim_invert_loop, ddim_sample_loop, ddpm_sample_loop
from ..model import MotionAutoencoder
from .noise import slerp
from .schedules import Schedule
from .subjects import Subject
from .timeline import Timeline

SAMPLERS = ("ddim", "ddpm")


class BlendError(ValueError):
    """A blend that cannot be made with these inputs."""


@dataclass
class BlendResult:
    """Generated features (R, T_out, J_ref, 13), un-normalised, on the reference skeleton."""

    features: np.ndarray
    timeline: Timeline
    alpha: np.ndarray
    sampler: str
    steps: int
    seed: int
    timings: dict[str, float] = field(default_factory=dict)
    inverted: dict[str, np.ndarray] = field(default_factory=dict)


def infer_mode(ref: Subject, tgt: Subject, mode: str | None) -> str:
    same = ref.character.same_skeleton(tgt.character)
    if mode in (None, "auto"):
        return "in_skel" if same else "cross"
    if mode == "in_skel" and not same:
        raise BlendError(
            f"mode in_skel needs one skeleton, but {ref.character.name} and "
            f"{tgt.character.name} differ; use mode=cross or mode=retarget"
        )
    if mode not in ("in_skel", "cross", "retarget"):
        raise BlendError(f"unknown mode {mode!r} (choose auto, in_skel, cross, retarget)")
    return mode


class BlendEngine:
    """Runs the diffusion model for blends: encode, invert, sample."""

    def __init__(
        self,
        net: MotionAutoencoder,
        *,
        diffusion_steps: int = 100,
        temporal_window: int = 31,
        tpose_row: str = "self",
        max_joints: int = 143,
        device: str | torch.device = "cpu",
        spacing: str = "ddim",
    ):
        # An unconditioned (AnyTop) model blends by its noise alone (spec E.8): no codes.
        self.net = net.eval()
        self.semantic = net.encoder is not None
        self.full = NoiseSchedule.cosine(diffusion_steps)
        self.spacing = spacing  # how fewer steps are chosen (NoiseSchedule.respaced)
        self.window, self.tpose_row = temporal_window, tpose_row
        self.max_joints = max_joints
        self.device = torch.device(device)

    # --- pieces ------------------------------------------------------------------------------
    def batch(self, samples: list[dict]) -> MotionBatch:
        width = self.net.decoder.embed.names[1].in_features
        for s in samples:
            if s["names"].shape[-1] != width:
                raise BlendError(
                    f"{s.get('source', s['character'])}: joint-name embeddings of "
                    f"width {s['names'].shape[-1]}, but the model reads {width} "
                    "(use a cache built with the model's name embedder)"
                )
            if s["motion"].shape[1] > self.max_joints:
                raise BlendError(
                    f"{s.get('source', s['character'])}: {s['motion'].shape[1]} "
                    f"joints, more than the model's limit of {self.max_joints}"
                )
        b = collate_motion(samples, self.window, self.tpose_row)
        return _to(b, self.device)

    def noise_schedule(self, steps: int) -> NoiseSchedule:
        if steps == self.full.num_steps:
            return self.full
        try:
            return self.full.respaced(steps, self.spacing)
        except ValueError as exc:
            raise BlendError(str(exc)) from None

    @torch.no_grad()
    def encode(self, batch: MotionBatch) -> torch.Tensor | None:
        """Semantic codes (B, T+1, d), slot 0 the rest pose; clip-local positions (spec E.4).
        None for an unconditioned model."""
        return self.net.encode(batch.motion, batch.condition())

    def _denoiser(self, batch: MotionBatch, z: torch.Tensor | None):
        """x̂0 = f(x_t, t) on this batch's skeletons with these codes, for the diffusion loops."""
        cond = batch.condition()
        return lambda x, t: self.net(x, t, cond, z)

    @torch.no_grad()
    def invert(
        self, batch: MotionBatch, z: torch.Tensor | None, sched: NoiseSchedule
    ) -> torch.Tensor:
        """DDIM inversion of each clip on its own skeleton with its own code (spec E.2)."""
        return ddim_invert_loop(self._denoiser(batch, z), batch.motion, sched)

    @torch.no_grad()
    def sample(
        self,
        batch: MotionBatch,
        z: torch.Tensor | None,
        x_T: torch.Tensor,
        sched: NoiseSchedule,
        sampler: str,
        generator: torch.Generator | None = None,
    ) -> torch.Tensor:
        model = self._denoiser(batch, z)
        if sampler == "ddim":
            return ddim_sample_loop(model, x_T, sched)
        return ddpm_sample_loop(model, x_T, sched, generator)

    # --- the whole blend ---------------------------------------------------------------------
    def blend(
        self,
        ref: Subject,
        tgt: Subject,
        *,
        overlap: int = 30,
        schedule: Schedule | None = None,
        mode: str | None = None,
        sampler: str | None = None,
        steps: int = 100,
        repetitions: int = 1,
        seed: int = 0,
        inversion: bool = True,
    ) -> BlendResult:
        """Blend ``ref`` into ``tgt`` (or retarget ``tgt`` onto ``ref``'s skeleton).

        ``sampler`` defaults to DDIM for blends and DDPM for retargeting; ``inversion=False``
        starts DDIM from pure noise (no DDIM inversion). Same seed, same output.
        """
        schedule = schedule or Schedule()
        mode = infer_mode(ref, tgt, mode)
        sampler = sampler or ("ddpm" if mode == "retarget" else "ddim")
        if sampler not in SAMPLERS:
            raise BlendError(f"unknown sampler {sampler!r} (choose {', '.join(SAMPLERS)})")
        if ref.clip is None and mode != "retarget":
            raise BlendError(
                f"{ref.character.name}: a rest pose alone can only be a "
                "retargeting reference (mode=retarget)"
            )
        if repetitions < 1:
            raise BlendError(f"repetitions must be >= 1, got {repetitions}")
        for s in (ref, tgt):  # name the input, not just the timeline
            if mode != "retarget" and s.clip is not None and s.n_frames < overlap:
                raise BlendError(
                    f"{s.source}: {s.n_frames} frames, shorter than the overlap "
                    f"({overlap}); pass a smaller overlap= or a longer clip"
                )
        tl = Timeline(ref.n_frames, tgt.n_frames, overlap, mode)
        alpha = tl.alpha(schedule)
        sched = self.noise_schedule(steps)
        g = torch.Generator().manual_seed(int(seed))
        timings: dict[str, float] = {}

        t0 = time.perf_counter()
        pair = self.batch([ref.sample(), tgt.sample()])
        z_pair = self.encode(pair)
        timings["encode"] = time.perf_counter() - t0

        use_inversion = inversion and sampler == "ddim"
        inv = {}
        t0 = time.perf_counter()
        if use_inversion and mode != "retarget":
            # the target's noise is only reused on its own skeleton
            todo = pair if mode == "in_skel" else self.batch([ref.sample()])
            z_inv = None if z_pair is None else z_pair[: len(todo), : todo.motion.shape[1] + 1]
            noise = self.invert(todo, z_inv, sched)
            inv["ref"] = noise[0, : ref.n_frames, : ref.character.n_joints]
            if mode == "in_skel":
                inv["tgt"] = noise[1, : tgt.n_frames, : tgt.character.n_joints]
        timings["inversion"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        z = (
            None
            if z_pair is None
            else self._mixed_codes(z_pair, tl, alpha, ref.n_frames, tgt.n_frames)
        )
        n_j = ref.character.n_joints
        x_T = torch.randn((repetitions, tl.n_out, n_j, 13), generator=g).to(self.device)
        if inv:
            x_T = self._aligned_noise(x_T, inv, tl, alpha)
        out_shape = np.zeros((tl.n_out, n_j, 13))
        batch = self.batch([ref.sample(out_shape)] * repetitions)
        z_rep = None if z is None else z.expand(repetitions, -1, -1)
        x0 = self.sample(batch, z_rep, x_T, sched, sampler, g)
        timings["sampling"] = time.perf_counter() - t0
        c = ref.character
        feats = denormalize(
            x0.cpu().double().numpy(), c.mean.astype(np.float64), c.std.astype(np.float64)
        )
        return BlendResult(
            feats,
            tl,
            alpha,
            sampler,
            sched.num_steps,
            int(seed),
            timings,
            {k: v.cpu().numpy() for k, v in inv.items()},
        )

    def _mixed_codes(
        self, z_pair: torch.Tensor, tl: Timeline, alpha: np.ndarray, n_ref: int, n_tgt: int
    ) -> torch.Tensor:
        """Semantic LERP on the output timeline (spec E.4); slot 0 keeps the ref rest code."""
        d = z_pair.shape[-1]
        z_ref = torch.zeros(tl.n_out + 1, d, device=z_pair.device)
        z_tgt = torch.zeros_like(z_ref)
        if tl.mode != "retarget":
            z_ref[1 : 1 + n_ref] = z_pair[0, 1 : 1 + n_ref]
        z_tgt[1 + tl.tgt_s : 1 + tl.tgt_s + n_tgt] = z_pair[1, 1 : 1 + n_tgt]
        a = torch.as_tensor(np.concatenate([[0.0], alpha]), dtype=z_ref.dtype, device=z_ref.device)[
            :, None
        ]
        z = z_ref + a * (z_tgt - z_ref)
        z[0] = z_pair[0, 0]
        return z[None]

    def _aligned_noise(
        self, x_T: torch.Tensor, inv: dict, tl: Timeline, alpha: np.ndarray
    ) -> torch.Tensor:
        """Starting noise (spec E.5): inverted noise on pure zones, SLERP on the transition."""
        x = x_T.clone()
        s, e = tl.transition
        ref_inv = inv["ref"]
        x[:, :s] = ref_inv[:s]
        if "tgt" in inv:
            x[:, e:] = inv["tgt"][e - tl.tgt_s :]
            other = inv["tgt"][: e - s]
        else:
            other = None
        a = torch.as_tensor(alpha[s:e], device=x.device)
        for r in range(len(x)):
            v1 = (other if other is not None else x_T[r, s:e]).reshape(e - s, -1)
            x[r, s:e] = slerp(ref_inv[s:e].reshape(e - s, -1), v1, a).reshape(e - s, *x.shape[2:])
        return x


def _to(b: MotionBatch, device: torch.device) -> MotionBatch:
    if device.type == "cpu":
        return b
    for k, v in vars(b).items():
        if isinstance(v, torch.Tensor):
            setattr(b, k, v.to(device))
    return b
