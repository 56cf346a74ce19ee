"""The inference-side options of issue 26 (``BlendEngine(invert_from=, keep_input=)``) and the
training-side ones (``parameterization``, ``lambda_vel``), on the tiny trained checkpoint and
on oracle models whose right answer is known."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from nmb_lightning.blending import make_engine
from nmb_lightning.blending.engine import BlendError, BlendJob
from nmb_lightning.blending.subjects import cached_subject
from nmb_lightning.data.collate import Conditions
from nmb_lightning.diffusion import NoiseSchedule
from nmb_lightning.diffusion.losses import diffusion_loss, temporal_difference_mse
from nmb_lightning.diffusion.samplers import ddim_invert_loop, ddim_sample_loop
from nmb_lightning.model import build_model


def _subject(model, spec: str):
    char, stem = spec.split("/", 1)
    return cached_subject(model.open_cache(required=True), char, stem, source=spec)


@pytest.fixture(scope="module")
def walk_run(tiny_model):
    return _subject(tiny_model, "Wolf/Wolf___Walk_0"), _subject(tiny_model, "Wolf/Wolf___Run_0")


def test_keep_input_gives_the_users_frames_back_and_generates_the_transition(tiny_model, walk_run):
    ref, tgt = walk_run
    plain = make_engine(tiny_model).blend(ref, tgt, overlap=20, steps=5)
    kept = make_engine(tiny_model, keep_input=True).blend(ref, tgt, overlap=20, steps=5)
    s, e = kept.timeline.transition
    out = kept.features[0]
    np.testing.assert_allclose(out[:s], ref.features[:s], atol=1e-4, rtol=1e-4)
    np.testing.assert_allclose(out[e:], tgt.features[e - kept.timeline.tgt_s :], atol=1e-4)
    # the released behaviour regenerates the pure zones (an untrained model: far from them)
    assert np.abs(plain.features[0][:s] - ref.features[:s]).max() > 1e-2
    # the transition is the model's: neither the reference's nor the target's frames
    assert np.abs(out[s:e] - ref.features[s:e]).max() > 1e-3
    assert np.abs(out[s:e] - tgt.features[: e - s]).max() > 1e-3


def test_keep_input_in_a_batch_keeps_each_jobs_own_frames(tiny_model, walk_run):
    ref, tgt = walk_run
    raven = _subject(tiny_model, "Raven/Raven___Walk_0")
    engine = make_engine(tiny_model, keep_input=True)
    jobs = [BlendJob(ref, tgt, overlap=20), BlendJob(raven, ref, overlap=15, mode="cross")]
    a, b = engine.blend_many(jobs, steps=4)
    s = a.timeline.transition[0]
    np.testing.assert_allclose(a.features[0][:s], ref.features[:s], atol=1e-4)
    s = b.timeline.transition[0]
    np.testing.assert_allclose(b.features[0][:s], raven.features[:s], atol=1e-4)
    alone = engine.blend(raven, ref, overlap=15, mode="cross", steps=4)
    np.testing.assert_allclose(b.features, alone.features, atol=2e-4, rtol=1e-4)


def test_feather_keeps_the_pure_zones_and_changes_only_the_transition(tiny_model, walk_run):
    """feather=w: the pure zones are still the input's own, the transition is another one;
    feather=0 is keep_input unchanged."""
    ref, tgt = walk_run
    hard = make_engine(tiny_model, keep_input=True).blend(ref, tgt, overlap=20, steps=5)
    zero = make_engine(tiny_model, keep_input=True, feather=0).blend(ref, tgt, overlap=20, steps=5)
    np.testing.assert_array_equal(zero.features, hard.features)
    soft = make_engine(tiny_model, keep_input=True, feather=8).blend(ref, tgt, overlap=20, steps=5)
    s, e = soft.timeline.transition
    out = soft.features[0]
    np.testing.assert_allclose(out[:s], ref.features[:s], atol=1e-4, rtol=1e-4)
    np.testing.assert_allclose(out[e:], tgt.features[e - soft.timeline.tgt_s :], atol=1e-4)
    assert np.abs(out[s:e] - hard.features[0][s:e]).max() > 1e-3
    with pytest.raises(BlendError, match="feather"):
        make_engine(tiny_model, keep_input=True, feather=-1)


def test_from_crossfade_starts_the_transition_there_and_runs_only_its_steps(tiny_model, walk_run):
    """from_crossfade=0.4 of 5 steps: 2 denoising calls, not the chain's; the pure zones
    the input's own; the same blend batched beside a cross blend (where the unused upper
    steps are computed and overwritten) equals it alone (where they are skipped)."""
    ref, tgt = walk_run
    engine = make_engine(tiny_model, keep_input=True, from_crossfade=0.4)
    calls = []
    engine.progress = lambda stage, done, total: calls.append((stage, total))
    out = engine.blend(ref, tgt, overlap=20, steps=5)
    assert {c for c in calls if c[0] == "sampling"} == {("sampling", 2)}
    assert sum(c[0] == "sampling" for c in calls) == 2
    s, e = out.timeline.transition
    np.testing.assert_allclose(out.features[0][:s], ref.features[:s], atol=1e-4, rtol=1e-4)
    np.testing.assert_allclose(
        out.features[0][e:], tgt.features[e - out.timeline.tgt_s :], atol=1e-4
    )
    full = make_engine(tiny_model, keep_input=True).blend(ref, tgt, overlap=20, steps=5)
    assert np.abs(out.features[0][s:e] - full.features[0][s:e]).max() > 1e-3
    engine.progress = None
    raven = _subject(tiny_model, "Raven/Raven___Walk_0")
    jobs = [BlendJob(ref, tgt, overlap=20), BlendJob(raven, ref, overlap=15, mode="cross")]
    batched = engine.blend_many(jobs, steps=5)[0]
    np.testing.assert_allclose(batched.features, out.features, atol=2e-4, rtol=1e-4)
    with pytest.raises(BlendError, match="keep_input"):
        make_engine(tiny_model, from_crossfade=0.4)


def test_crossfade_states_are_each_inputs_own_at_the_ends_and_lerp_the_clean_level():
    """α = 0 gives the reference's states, α = 1 the target's, at every level; the clean
    level is the features' LERP."""
    from nmb_lightning.blending.engine import _crossfade_states

    sched = NoiseSchedule.cosine(100).respaced(5, "ddim")
    g = torch.Generator().manual_seed(0)
    x0r, x0t = torch.randn(6, 3, 13, generator=g), torch.randn(6, 3, 13, generator=g)
    a = sched.alphas_cumprod

    def states(x0):
        eps = torch.randn(x0.shape, generator=g)
        lv = [float(np.sqrt(a[i])) * x0 + float(np.sqrt(1 - a[i])) * eps for i in range(1, 5)]
        return torch.stack([x0, *lv, eps])

    ref, tgt = states(x0r), states(x0t)
    alpha = np.array([0.0, 0.0, 0.3, 0.7, 1.0, 1.0])
    mix = _crossfade_states(ref, tgt, alpha, sched)
    torch.testing.assert_close(mix[:, :2], ref[:, :2], atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(mix[:, 4:], tgt[:, 4:], atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(mix[0, 2], 0.7 * x0r[2] + 0.3 * x0t[2], atol=1e-5, rtol=1e-5)


def test_noise_scale_scales_only_the_fresh_noise(tiny_model, walk_run):
    """noise_scale: a cross blend's fresh starting noise at that std (0: every repetition the
    same), an in-skeleton blend (all its noise inverted) unchanged."""
    ref, tgt = walk_run
    raven = _subject(tiny_model, "Raven/Raven___Walk_0")
    cold = make_engine(tiny_model, noise_scale=0.0)
    out = cold.blend(raven, ref, overlap=15, mode="cross", steps=4, repetitions=2)
    np.testing.assert_allclose(out.features[0], out.features[1], atol=1e-4)
    warm = make_engine(tiny_model).blend(
        raven, ref, overlap=15, mode="cross", steps=4, repetitions=2
    )
    assert np.abs(warm.features[0] - warm.features[1]).max() > 1e-3
    a = make_engine(tiny_model, noise_scale=0.3).blend(ref, tgt, overlap=20, steps=4)
    b = make_engine(tiny_model).blend(ref, tgt, overlap=20, steps=4)
    np.testing.assert_array_equal(a.features, b.features)
    with pytest.raises(BlendError, match="noise_scale"):
        make_engine(tiny_model, noise_scale=-1.0)


def test_invert_from_skips_the_calls_below_it(tiny_model, walk_run):
    ref, tgt = walk_run
    calls = {}
    for k in (0, 2):
        engine = make_engine(tiny_model, invert_from=k)
        seen: list[tuple[str, int]] = []
        engine.progress = lambda stage, i, n, seen=seen: seen.append((stage, n))
        res = engine.blend(ref, tgt, overlap=20, steps=5)
        calls[k] = {n for stage, n in seen if stage == "inversion"}
        assert res.inverted["ref"].shape == ref.features.shape
    assert calls == {0: {5}, 2: {3}}
    with pytest.raises(BlendError, match="past the last"):
        make_engine(tiny_model, invert_from=5).blend(ref, tgt, overlap=20, steps=5)


def test_an_exact_model_inverts_and_regenerates_its_input_from_any_start():
    """With an oracle x̂0 (the true clip), DDIM inversion from index k and sampling back
    return x0; the recorded states are the chain's own levels."""
    x0 = torch.randn(2, 12, 4, 13, dtype=torch.float64)
    sched = NoiseSchedule.cosine(100).respaced(10)
    for k in (0, 3):
        states: list[torch.Tensor] = []
        noise = ddim_invert_loop(lambda x, t: x0, x0, sched, start=k, states=states)
        assert len(states) == sched.num_steps + 1 and states[-1] is noise
        abar = sched.alphas_cumprod
        for i in range(1, k + 1):
            torch.testing.assert_close(states[i], abar[i] ** 0.5 * x0)
        back = ddim_sample_loop(lambda x, t: x0, noise, sched)
        torch.testing.assert_close(back, x0)


def test_the_v_parameterization_returns_x0_hat_from_the_skip_and_the_network():
    torch.manual_seed(0)
    v = build_model(8, d=16, layers=1, ffn=32, parameterization="v").eval()
    x0net = build_model(8, d=16, layers=1, ffn=32).eval()
    x0net.load_state_dict(v.state_dict())  # same weights: the buffers are not persistent
    b, t_len, j = 1, 6, 3
    cond = Conditions(
        rest=torch.randn(b, j, 13),
        names=torch.zeros(b, j, 8),
        relations=torch.zeros(b, j, j, dtype=torch.long),
        distances=torch.zeros(b, j, j, dtype=torch.long),
        joint_mask=torch.ones(b, j, dtype=torch.bool),
        temporal_mask=torch.ones(b, t_len + 1, t_len + 1, dtype=torch.bool),
        crop_start=torch.zeros(b, dtype=torch.long),
    )
    x = torch.randn(b, t_len, j, 13)
    z = v.encode(x, cond)
    abar = NoiseSchedule.cosine(100).alphas_cumprod
    for t in (0, 50, 99):
        tt = torch.full((b,), t)
        f = x0net(x, tt, cond, z)
        want = abar[t] ** 0.5 * x - (1 - abar[t]) ** 0.5 * f
        torch.testing.assert_close(v(x, tt, cond, z), want.float())
    # at t = 0 the skip carries x_t: x̂0 is within 2.5 % of |F| of the input, whatever F
    f0 = x0net(x, torch.zeros(b, dtype=torch.long), cond, z)
    err = (v(x, torch.zeros(b, dtype=torch.long), cond, z) - x).abs().max()
    assert err <= 0.026 * f0.abs().max() + 1e-3 * x.abs().max()
    with pytest.raises(ValueError, match="parameterization"):
        build_model(8, parameterization="eps")


def test_the_temporal_difference_loss_sees_jitter_that_l2_averages_away():
    t_len, j = 20, 3
    x0 = torch.linspace(0, 1, t_len)[None, :, None, None].expand(1, t_len, j, 13).clone()
    fm = torch.ones(1, t_len, dtype=torch.bool)
    jm = torch.ones(1, j, dtype=torch.bool)
    flip = 0.1 * (-1.0) ** torch.arange(t_len)[None, :, None, None]  # ±0.1, alternating
    shift = torch.full_like(x0, 0.1)  # the same L2 error, no jitter
    assert temporal_difference_mse(x0, x0 + shift, fm, jm).item() == pytest.approx(0, abs=1e-12)
    assert temporal_difference_mse(x0, x0 + flip, fm, jm).item() == pytest.approx(0.04)
    mean = torch.zeros(1, j, 13)
    std = torch.ones(1, j, 13)
    plain = diffusion_loss(x0, x0 + flip, mean, std, fm, jm, lambda_rot=0)
    both = diffusion_loss(x0, x0 + flip, mean, std, fm, jm, lambda_rot=0, lambda_vel=2.0)
    assert "loss_vel" not in plain
    assert both["loss"].item() == pytest.approx(plain["loss"].item() + 2 * 0.04)
