"""Blending and retargeting with a trained NMB model (spec E.2-E.7).

Every stage works on batches: ref and tgt are encoded and DDIM-inverted together, and the
repetitions of a stochastic blend are sampled as one batch.
"""

from __future__ import annotations

import hashlib
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from ..data.collate import MotionBatch, Sample, collate_motion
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
    same = ref.character.same_topology(tgt.character)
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


@dataclass
class BlendJob:
    """One blend request of :meth:`BlendEngine.blend_many` (the keywords of ``blend``)."""

    ref: Subject
    tgt: Subject
    overlap: int = 30
    schedule: Schedule | None = None
    mode: str | None = None
    sampler: str | None = None
    repetitions: int = 1
    seed: int = 0
    inversion: bool = True


@dataclass
class _Plan:
    job: BlendJob
    mode: str
    sampler: str
    timeline: Timeline
    alpha: np.ndarray
    generator: torch.Generator
    invert: bool
    inverted: dict[str, torch.Tensor] = field(default_factory=dict)
    # with keep_input: each inverted clip's states (N+1, T, J, 13), ``ddim_invert_loop``'s
    states: dict[str, torch.Tensor] = field(default_factory=dict)


def inversion_key(
    sample: Sample, sched: NoiseSchedule, spacing: str, start: int = 0, states: bool = False
) -> str:
    """What a clip's DDIM inversion depends on, hashed: the normalised clip and every
    skeleton condition the network reads, the schedule's steps, the chain index it starts
    at, and whether the entry keeps every state or only the noise."""
    h = hashlib.blake2b(digest_size=16)
    h.update(f"{sched.num_steps}|{spacing}|{start}|{states}|{sample.crop_start}|".encode())
    for name in ("motion", "rest", "names", "mean", "std", "relations", "distances"):
        a = np.ascontiguousarray(getattr(sample, name))
        h.update(f"{name}{a.shape}{a.dtype}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


class InversionCache:
    """Inverted noise by :func:`inversion_key`, at most ``size`` clips and ``max_mb`` of
    tensors (oldest dropped first).

    An entry is a clip's noise, or with ``keep_input`` its whole inversion trajectory (every
    step's state: 21 × a clip at 20 steps, ~8 MB for a 200-frame Boa), so the bound is in
    bytes as well as entries: a long session's memory then stops growing at the bound
    (``bench soak``). It belongs to one engine, i.e. one network: the key does not cover the
    weights."""

    def __init__(self, size: int = 512, max_mb: float = 1024.0):
        self.size, self.max_bytes = size, int(max_mb * 2**20)
        self._store: OrderedDict[str, torch.Tensor] = OrderedDict()
        self.bytes = 0
        self.hits = self.misses = 0

    def __contains__(self, key: str) -> bool:
        return key in self._store

    def __len__(self) -> int:
        return len(self._store)

    def get(self, key: str) -> torch.Tensor:
        self.hits += 1
        self._store.move_to_end(key)
        return self._store[key]

    def put(self, key: str, noise: torch.Tensor) -> None:
        self.misses += 1
        if key in self._store:
            self.bytes -= self._store.pop(key).nbytes
        self._store[key] = noise.clone()  # not a view of the whole batch's noise
        self.bytes += self._store[key].nbytes
        while len(self._store) > 1 and (
            len(self._store) > self.size or self.bytes > self.max_bytes
        ):
            self.bytes -= self._store.popitem(last=False)[1].nbytes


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
        invert_from: int = 0,
        keep_input: bool = False,
        feather: int = 0,
        noise_scale: float = 1.0,
        from_crossfade: float = 0.0,
    ):
        """``invert_from`` = k ≥ 1 starts DDIM inversion at chain index k from √ᾱ_k·x0 (0:
        the released code, from the clean clip). ``keep_input``: the pure zones are not
        generated but put back at every sampling step as the input's inversion states (motion
        in-betweening by inpainting), so only the transition is generated and the user's own
        frames come back unchanged (in-skeleton: both zones; cross: the reference's).
        ``feather`` = w > 0 (with ``keep_input``): the inputs' states also enter the first and
        last w transition frames, weighted down linearly away from each seam, at every step but
        the last (which keeps the pure zones exactly and leaves the transition generated), so
        the transition is drawn towards the frames it must meet. ``noise_scale``: the
        standard deviation of a blend's fresh starting noise, where no inverted noise exists (a
        cross-skeleton blend's target side, ``inversion=False``); 1 is the paper's N(0, I),
        lower values sample at a lower temperature. Inverted noise and retargeting's DDPM chain
        are never scaled. ``from_crossfade`` = f in (0, 1] (with ``keep_input``, in-skeleton
        blends): the transition is not generated from noise but from the two inputs' crossfade
        taken to the noise level of the last k = round(f·N) of the N steps (their features
        LERPed, their inversion noises SLERPed, both with the blend's α), and only those k
        steps run, with the mixed semantics (SDEdit on the crossfade, f its strength): the
        model keeps the crossfade's smooth large-scale motion and re-makes its detail. 0: the
        released generation from the SLERPed noise."""
        # An unconditioned (AnyTop) model blends by its noise alone (spec E.8): no codes.
        self.net = net.eval()
        self.semantic = net.encoder is not None
        self.full = NoiseSchedule.cosine(diffusion_steps)
        self.spacing = spacing  # how fewer steps are chosen (NoiseSchedule.respaced)
        if invert_from < 0:
            raise BlendError(f"invert_from must be >= 0, got {invert_from}")
        self.invert_from, self.keep_input = int(invert_from), bool(keep_input)
        if feather < 0:
            raise BlendError(f"feather must be >= 0 frames, got {feather}")
        self.feather = int(feather)
        if not noise_scale >= 0:
            raise BlendError(f"noise_scale must be >= 0, got {noise_scale}")
        self.noise_scale = float(noise_scale)
        if not 0.0 <= from_crossfade <= 1.0:
            raise BlendError(
                f"from_crossfade must be in [0, 1] (a share of the steps), got {from_crossfade}"
            )
        if from_crossfade and not keep_input:
            raise BlendError(
                "from_crossfade needs keep_input=true (it starts from the inputs' states)"
            )
        self.from_crossfade = float(from_crossfade)
        self.window, self.tpose_row = temporal_window, tpose_row
        self.max_joints = max_joints
        self.device = torch.device(device)
        # progress(stage, done, total) after each denoising call: the CLI's progress lines
        self.progress: Callable[[str, int, int], None] | None = None
        # inverted clips kept for reuse (the evaluation protocol blends each clip in several
        # pairs and settings); None: every blend inverts its own clips
        self.inversions: InversionCache | None = None
        # clips per inversion call: on a CPU one clip at a time (no padding to the longer
        # clip: 19 % faster for the zoo's in-skeleton pairs), elsewhere all in one batch
        self.inversion_batch: int | None = 1 if self.device.type == "cpu" else None

    # --- pieces ------------------------------------------------------------------------------
    def batch(self, samples: list[Sample]) -> MotionBatch:
        width = self.net.decoder.embed.names[1].in_features
        for s in samples:
            if s.names.shape[-1] != width:
                raise BlendError(
                    f"{s.source or s.character}: joint-name embeddings of "
                    f"width {s.names.shape[-1]}, but the model reads {width} "
                    "(use a cache built with the model's name embedder)"
                )
            if s.motion.shape[1] > self.max_joints:
                raise BlendError(
                    f"{s.source or s.character}: {s.motion.shape[1]} "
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

    def _denoiser(
        self, batch: MotionBatch, z: torch.Tensor | None, stage: str = "", total: int = 0
    ):
        """x̂0 = f(x_t, t) on this batch's skeletons with these codes, for the diffusion loops."""
        cond = batch.condition()
        if self.progress is None:
            return lambda x, t: self.net(x, t, cond, z)
        done = [0]

        def model(x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
            out = self.net(x, t, cond, z)
            done[0] += 1
            self.progress(stage, done[0], total)
            return out

        return model

    @torch.no_grad()
    def invert(
        self,
        batch: MotionBatch,
        z: torch.Tensor | None,
        sched: NoiseSchedule,
        states: list[torch.Tensor] | None = None,
    ) -> torch.Tensor:
        """DDIM inversion of each clip on its own skeleton with its own code (spec E.2), from
        chain index :attr:`invert_from`; ``states`` receives every state (see
        :func:`ddim_invert_loop`)."""
        start = self.invert_from
        if start >= sched.num_steps:
            raise BlendError(f"invert_from={start} is past the last of the {sched.num_steps} steps")
        model = self._denoiser(batch, z, "inversion", sched.num_steps - start)
        return ddim_invert_loop(model, batch.motion, sched, start, states)

    @torch.no_grad()
    def sample(
        self,
        batch: MotionBatch,
        z: torch.Tensor | None,
        x_T: torch.Tensor,
        sched: NoiseSchedule,
        sampler: str,
        generator: torch.Generator | None = None,
        noise=None,
        project=None,
        start: int | None = None,
    ) -> torch.Tensor:
        """``noise(x)``: a DDPM chain's per-step noise (default: ``generator``'s draws);
        ``project(i, x)``: DDIM's state rewritten after step i; ``start``: DDIM's first chain
        index, ``x_T`` at its level (see ``ddim_sample_loop``)."""
        first = sched.num_steps - 1 if start is None else start
        model = self._denoiser(batch, z, "sampling", first + 1)
        if sampler == "ddim":
            return ddim_sample_loop(model, x_T, sched, project=project, start=start)
        return ddpm_sample_loop(model, x_T, sched, generator, noise)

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
        job = BlendJob(ref, tgt, overlap, schedule, mode, sampler, repetitions, seed, inversion)
        return self.blend_many([job], steps=steps)[0]

    def blend_many(self, jobs: list[BlendJob], *, steps: int = 100) -> list[BlendResult]:
        """Several blends in one set of denoising calls: the clips of all jobs are encoded,
        inverted and sampled as one padded batch (joints and frames masked, as in training).

        Each job's output equals its own :meth:`blend` up to float rounding: its starting
        noise, and a DDPM chain's per-step noise, come from its own seeded generator with its
        own shapes. Jobs must share ``steps``; timings are the batch's, split evenly.
        """
        if not jobs:
            return []
        plans = [self._plan(j) for j in jobs]
        if len({p.sampler for p in plans}) > 1:
            raise BlendError("blend_many: jobs of one batch must share the sampler")
        sched = self.noise_schedule(steps)
        timings: dict[str, float] = {}

        t0 = time.perf_counter()
        inputs = self.batch([s for p in plans for s in (p.job.ref.sample(), p.job.tgt.sample())])
        z_all = self.encode(inputs)
        timings["encode"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        todo = [  # (plan, role, row of z_all) of each clip to invert
            (p, role, 2 * k + r)
            for k, p in enumerate(plans)
            if p.invert
            for r, role in enumerate(("ref", "tgt") if p.mode == "in_skel" else ("ref",))
        ]
        if todo:
            self._invert_clips(todo, z_all, sched)
        timings["inversion"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        samples, starts, codes = [], [], []
        for k, p in enumerate(plans):
            ref, tgt, tl = p.job.ref, p.job.tgt, p.timeline
            n_j, reps = ref.character.n_joints, p.job.repetitions
            if z_all is not None:
                codes.append(
                    self.mixed_codes(
                        z_all[2 * k : 2 * k + 2], tl, p.alpha, ref.n_frames, tgt.n_frames
                    ).expand(reps, -1, -1)
                )
            x_T = torch.randn((reps, tl.n_out, n_j, 13), generator=p.generator)
            if p.mode != "retarget":  # retargeting keeps the paper's DDPM chain as it is
                x_T = x_T * self.noise_scale
            x_T = x_T.to(self.device)
            if p.inverted:
                x_T = self._aligned_noise(x_T, p.inverted, tl, p.alpha)
            starts.append(x_T)
            samples += [ref.sample(np.zeros((tl.n_out, n_j, 13)))] * reps
        batch = self.batch(samples)
        x_T = _stack_padded(starts, batch.motion.shape[1:])
        z = None if z_all is None else _stack_padded(codes, (x_T.shape[1] + 1, codes[0].shape[-1]))
        keep = self.keep_input and any(p.states for p in plans)
        k = self.crossfade_steps(sched.num_steps)
        project = self._projector(plans, x_T, sched, k) if keep else None
        start = None
        if keep and k and all(self._starts_from_crossfade(p) for p in plans):
            # every row is known above step k: start there instead of computing discarded steps
            x_T, start = project(k, x_T), k - 1
        x0 = self.sample(
            batch,
            z,
            x_T,
            sched,
            plans[0].sampler,
            noise=self._chain_noise(plans),
            project=project,
            start=start,
        )
        timings["sampling"] = time.perf_counter() - t0

        results, row = [], 0
        share = {k: v / len(plans) for k, v in timings.items()}
        for p, start in zip(plans, starts, strict=True):
            c = p.job.ref.character
            out = x0[row : row + len(start), : start.shape[1], : start.shape[2]]
            row += len(start)
            feats = denormalize(
                out.cpu().double().numpy(), c.mean.astype(np.float64), c.std.astype(np.float64)
            )
            results.append(
                BlendResult(
                    feats,
                    p.timeline,
                    p.alpha,
                    p.sampler,
                    sched.num_steps,
                    int(p.job.seed),
                    dict(share),
                    {k: v.cpu().numpy() for k, v in p.inverted.items()},
                )
            )
        return results

    def _invert_clips(
        self, todo: list[tuple[_Plan, str, int]], z_all: torch.Tensor | None, sched: NoiseSchedule
    ) -> None:
        """DDIM-invert the clips of ``todo`` (plan, role, row of ``z_all``) into the plans, in
        padded batches of :attr:`inversion_batch` clips. With :attr:`inversions` set, a clip
        already inverted (same sample, same schedule) is taken from it and a clip met twice is
        inverted once: inversion is deterministic, so reuse changes nothing but the time."""
        subjects = [getattr(p.job, role) for p, role, _ in todo]
        samples = [s.sample() for s in subjects]
        cache = self.inversions
        keep = self.keep_input
        keys = [inversion_key(x, sched, self.spacing, self.invert_from, keep) for x in samples]
        got: dict[str, torch.Tensor] = {}
        first: dict[str, int] = {}  # key -> the todo entry that inverts it
        for i, key in enumerate(keys):
            if key in got or key in first:
                continue
            if cache is not None and key in cache:
                got[key] = cache.get(key)
            else:
                first[key] = i
        missing = list(first.values())
        size = self.inversion_batch or len(missing)
        for c in range(0, len(missing), size):
            rows = missing[c : c + size]
            clips = self.batch([samples[i] for i in rows])
            z_inv = None
            if z_all is not None:
                z_inv = z_all[[todo[i][2] for i in rows], : clips.motion.shape[1] + 1]
            states: list[torch.Tensor] | None = [] if keep else None
            noise = self.invert(clips, z_inv, sched, states)
            every = torch.stack(states, 0) if keep else noise[None]  # (S, B, T, J, 13)
            for r, i in enumerate(rows):
                s = subjects[i]
                got[keys[i]] = every[:, r, : s.n_frames, : s.character.n_joints]
                if cache is not None:
                    cache.put(keys[i], got[keys[i]])
        for (p, role, _), key in zip(todo, keys, strict=True):
            p.inverted[role] = got[key][-1]
            if keep:
                p.states[role] = got[key]

    def _plan(self, job: BlendJob) -> _Plan:
        """The checks and the timeline of one job (errors name its inputs)."""
        ref, tgt = job.ref, job.tgt
        mode = infer_mode(ref, tgt, job.mode)
        sampler = job.sampler or ("ddpm" if mode == "retarget" else "ddim")
        if sampler not in SAMPLERS:
            raise BlendError(f"unknown sampler {sampler!r} (choose {', '.join(SAMPLERS)})")
        if ref.clip is None and mode != "retarget":
            raise BlendError(
                f"{ref.character.name}: a rest pose alone can only be a "
                "retargeting reference (mode=retarget)"
            )
        if job.repetitions < 1:
            raise BlendError(f"repetitions must be >= 1, got {job.repetitions}")
        for s in (ref, tgt):  # name the input, not just the timeline
            if mode != "retarget" and s.clip is not None and s.n_frames < job.overlap:
                raise BlendError(
                    f"{s.source}: {s.n_frames} frames, shorter than the overlap "
                    f"({job.overlap}); pass a smaller overlap= or a longer clip"
                )
        tl = Timeline(ref.n_frames, tgt.n_frames, job.overlap, mode)
        return _Plan(
            job,
            mode,
            sampler,
            tl,
            tl.alpha(job.schedule or Schedule()),
            torch.Generator().manual_seed(int(job.seed)),
            # the target's noise is only reused on its own skeleton
            invert=job.inversion and sampler == "ddim" and mode != "retarget",
        )

    def _chain_noise(self, plans: list[_Plan]):
        """Per-step noise of a stochastic chain: each job's rows from its own generator, drawn
        with its own shapes (so a job batched with others gets the draws it gets alone)."""

        def draw(x: torch.Tensor) -> torch.Tensor:
            out = torch.zeros_like(x)
            row = 0
            for p in plans:
                n, t, j = p.job.repetitions, p.timeline.n_out, p.job.ref.character.n_joints
                e = torch.randn((n, t, j, x.shape[-1]), generator=p.generator, dtype=x.dtype)
                out[row : row + n, :t, :j] = e.to(x.device)
                row += n
            return out

        return draw

    def mixed_codes(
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

    def crossfade_steps(self, steps: int) -> int:
        """How many of ``steps`` a transition from the crossfade runs (0: it is generated from
        noise)."""
        return max(1, round(self.from_crossfade * steps)) if self.from_crossfade else 0

    def _starts_from_crossfade(self, p: _Plan) -> bool:
        """Whether :attr:`from_crossfade` applies to this plan (an in-skeleton blend with both
        inputs' states)."""
        return (
            bool(self.from_crossfade) and p.mode == "in_skel" and {"ref", "tgt"} <= p.states.keys()
        )

    def _projector(self, plans: list[_Plan], x_T: torch.Tensor, sched: NoiseSchedule, k: int = 0):
        """``project(i, x)`` for DDIM sampling that keeps the inputs' pure zones: after step
        i, those frames become the input's inversion state of level ᾱ_{i-1} (the clean input
        after the last step); the transition is left to the model, except with
        :attr:`feather` and :attr:`from_crossfade` (``k`` of the steps; see the constructor). Rows
        follow ``x_T``'s."""
        n_states = max(len(st) for p in plans for st in p.states.values())
        known = torch.zeros((n_states, *x_T.shape), dtype=x_T.dtype)
        weight = torch.zeros(x_T.shape[:2], dtype=x_T.dtype)  # 1 on them, the feather's ramp
        # rows from the crossfade: the transition too is known after the steps i >= k
        above = torch.zeros(x_T.shape[:2], dtype=torch.bool)
        row = 0
        for p in plans:
            tl, reps = p.timeline, p.job.repetitions
            s, e = tl.transition
            w = min(self.feather, (e - s) // 2)
            ramp = torch.arange(w, 0, -1, dtype=x_T.dtype) / (w + 1)  # falls from the seam
            for role, lo, hi, off in (("ref", 0, s, 0), ("tgt", e, tl.n_out, tl.tgt_s)):
                if role not in p.states or hi <= lo:
                    continue
                st = p.states[role]  # (N+1, T_clip, J, 13)
                # the zone and the w transition frames beside it (the clip covers them)
                a, b = (lo, hi + w) if role == "ref" else (lo - w, hi)
                zone = torch.cat([st[0][None], st[:-1]], 0)[:, a - off : b - off]
                known[:, row : row + reps, a:b, : zone.shape[2]] = zone[:, None].cpu()
                weight[row : row + reps, lo:hi] = 1.0
                if w:
                    side = slice(hi, hi + w) if role == "ref" else slice(lo - w, lo)
                    weight[row : row + reps, side] = ramp if role == "ref" else ramp.flip(0)
            if self._starts_from_crossfade(p) and e > s:
                mix = _crossfade_states(
                    p.states["ref"][:, s:e], p.states["tgt"][:, : e - s], p.alpha[s:e], sched
                )
                known[1:, row : row + reps, s:e, : mix.shape[2]] = mix[:-1, None].cpu()
                above[row : row + reps, s:e] = True
            row += reps
        known = known.to(x_T.device)
        weight = weight.to(x_T.device)[..., None, None]
        hard = weight == 1.0  # the pure zones (the ramp stays below 1)
        above = above.to(x_T.device)[..., None, None] | hard
        soft = bool(self.feather)

        def project(i: int, x: torch.Tensor) -> torch.Tensor:
            if k and i >= k:
                x = torch.where(above, known[i], x)
            if soft and i > 0:
                return weight * known[i] + (1 - weight) * x
            return torch.where(hard, known[i], x)

        return project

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


def _crossfade_states(
    ref: torch.Tensor, tgt: torch.Tensor, alpha: np.ndarray, sched: NoiseSchedule
) -> torch.Tensor:
    """The two inputs' crossfade at every level of their inversions (N+1, T, J, 13; the
    transition's frames of each, entry 0 the clean clip as ``ddim_invert_loop`` keeps it):
    entry 0 LERPs the features; entry l at level ᾱ_l is √ᾱ_l·LERP(x0) + √(1−ᾱ_l)·SLERP(ε_l),
    ε_l each input's noise implied by its state (x_l = √ᾱ_l·x0 + √(1−ᾱ_l)·ε_l), so α = 0 gives
    the reference's own state; the last, the final noises, are SLERPed."""
    n, t = ref.shape[0] - 1, ref.shape[1]
    a = torch.as_tensor(alpha, dtype=ref.dtype, device=ref.device)
    x0 = ref[0] + a[:, None, None] * (tgt[0] - ref[0])
    out = torch.empty_like(ref)
    out[0] = x0
    for lvl in range(1, n + 1):
        if lvl == n:
            er, et, c0, c1 = ref[lvl], tgt[lvl], 0.0, 1.0
        else:
            abar = float(sched.alphas_cumprod[lvl])
            c0, c1 = float(np.sqrt(abar)), float(np.sqrt(1.0 - abar))
            er, et = (ref[lvl] - c0 * ref[0]) / c1, (tgt[lvl] - c0 * tgt[0]) / c1
        eps = slerp(er.reshape(t, -1), et.reshape(t, -1), a).reshape(er.shape)
        out[lvl] = c0 * x0 + c1 * eps
    return out


def _stack_padded(parts: list[torch.Tensor], tail: tuple) -> torch.Tensor:
    """Concatenate (n_i, *shape_i) tensors along rows, zero-padded to ``tail``."""
    out = parts[0].new_zeros((sum(len(p) for p in parts), *tail))
    row = 0
    for p in parts:
        out[(slice(row, row + len(p)), *(slice(0, n) for n in p.shape[1:]))] = p
        row += len(p)
    return out


def _to(b: MotionBatch, device: torch.device) -> MotionBatch:
    if device.type == "cpu":
        return b
    for k, v in vars(b).items():
        if isinstance(v, torch.Tensor):
            setattr(b, k, v.to(device))
    return b
