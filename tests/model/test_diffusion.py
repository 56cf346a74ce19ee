"""Schedule, samplers (golden values, exactness) and the loss."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from nmb_lightning.diffusion import (
    NoiseSchedule,
    ddim_invert_loop,
    ddim_sample_loop,
    ddim_step,
    ddpm_sample_loop,
    diffusion_loss,
    geodesic_loss,
    masked_mse,
)


def dummy(x, t):
    return 0.9 * x * torch.cos(t.to(x.dtype) / 100).reshape(-1, *([1] * (x.dim() - 1)))


@pytest.fixture
def x():
    return torch.randn(2, 5, 3, 13, generator=torch.Generator().manual_seed(0), dtype=torch.float64)


def test_cosine_schedule_values():
    s = NoiseSchedule.cosine()
    assert s.num_steps == 100
    assert s.betas[0] == pytest.approx(6.3e-4, rel=0.01) and s.betas[-1] == 0.999
    assert s.alphas_cumprod[-1] == pytest.approx(2.4e-7, rel=0.02)
    r = s.respaced(20, "even")
    assert r.num_steps == 20 and r.timesteps[0] == 0 and r.timesteps[-1] == 99
    np.testing.assert_allclose(r.alphas_cumprod, s.alphas_cumprod[r.timesteps])
    d = s.respaced(20)  # the reference's DDIM stride is the default
    assert list(d.timesteps) == list(range(0, 100, 5))
    np.testing.assert_allclose(d.alphas_cumprod, s.alphas_cumprod[d.timesteps])
    with pytest.raises(ValueError, match="spacing=even"):
        s.respaced(30)
    assert s.respaced(30, "even").num_steps == 30


def _textbook_ddim(model, x, alphas_cumprod, timesteps):
    """Song et al.'s deterministic DDIM update, written out in numpy from the paper (eq. 12,
    x0-parameterised), independently of the package's loop."""
    x = x.numpy().copy()
    for i in reversed(range(len(timesteps))):
        a_t = alphas_cumprod[i]
        a_prev = alphas_cumprod[i - 1] if i > 0 else 1.0
        t = torch.full((x.shape[0],), int(timesteps[i]))
        x0 = model(torch.from_numpy(x), t).numpy()
        eps = (x - np.sqrt(a_t) * x0) / np.sqrt(1 - a_t)
        x = np.sqrt(a_prev) * x0 + np.sqrt(1 - a_prev) * eps
    return x


def test_ddim_loop_matches_the_textbook_update(x):
    s = NoiseSchedule.cosine()
    for sched in (s, s.respaced(20), s.respaced(20, "even")):
        want = _textbook_ddim(dummy, x, np.asarray(sched.alphas_cumprod), sched.timesteps)
        np.testing.assert_allclose(ddim_sample_loop(dummy, x, sched).numpy(), want, rtol=1e-10)


def test_golden_loops(x):
    """Regression pins (recorded from this code) for the loops production runs; the textbook
    and exactness tests around them say the values are right."""
    s = NoiseSchedule.cosine()
    assert ddim_sample_loop(dummy, x, s).sum().item() == pytest.approx(-7.976451224480575)
    assert ddim_invert_loop(dummy, x, s).sum().item() == pytest.approx(-8.940580105095913)
    ddpm = ddpm_sample_loop(dummy, x, s, torch.Generator().manual_seed(1))
    assert ddpm.sum().item() == pytest.approx(0.39514756071270307)
    assert ddim_sample_loop(dummy, x, s.respaced(20, "even")).sum().item() == pytest.approx(
        -8.240010121317413
    )
    stoch = ddim_sample_loop(dummy, x, s, eta=1.0, generator=torch.Generator().manual_seed(2))
    assert stoch.sum().item() == pytest.approx(4.946678040735247)


def test_ddim_step_on_the_forward_process_is_exact(x):
    s = NoiseSchedule.cosine()
    noise = torch.randn_like(x)
    for i in (1, 40, 99):
        x_t = s.q_sample(x, torch.full((2,), i), noise)
        prev = ddim_step(x_t, x, s, i)
        want = s.q_sample(x, torch.full((2,), i - 1), noise)
        torch.testing.assert_close(prev, want)


def test_inversion_then_sampling_reproduces_the_input(x):
    s = NoiseSchedule.cosine()

    def oracle(x_t, t):
        return x

    x_T = ddim_invert_loop(oracle, x, s)
    torch.testing.assert_close(ddim_sample_loop(oracle, x_T, s), x)


def test_losses_ignore_padding():
    b, t, j = 2, 4, 5
    x0 = torch.randn(b, t, j, 13)
    pred = x0.clone()
    frame = torch.tensor([[True] * 4, [True, True, False, False]])
    joint = torch.tensor([[True] * 5, [True, True, True, False, False]])
    pred[1, 2:] += 10
    pred[1, :, 3:] += 10  # errors only in padding
    assert masked_mse(x0, pred, frame, joint).abs().max() < 1e-6
    pred[0, 0, 0, 0] += 2.0
    assert masked_mse(x0, pred, frame, joint)[0] == pytest.approx(4 / (4 * 5 * 13))
    ident = torch.tensor([1.0, 0, 0, 0, 1, 0]).expand(b, t, j, 6).clone()
    rot_z = torch.tensor([0.0, 1, 0, -1, 0, 0])  # 90 degrees about z
    other = ident.clone()
    other[0, 0, 0] = rot_z
    other[1, 3, 4] = torch.zeros(6)  # padding may hold anything
    g = geodesic_loss(ident, other, frame, joint)
    floor = np.arccos(1 - 1e-6)  # the reference's clamp keeps acos away from its singularity
    assert g[0] == pytest.approx((np.pi / 2 + 19 * floor) / 20, rel=1e-3)
    assert g[1] == pytest.approx(floor, rel=2e-2)  # float32 acos near 1
    losses = diffusion_loss(x0, x0, torch.zeros(b, j, 13), torch.ones(b, j, 13), frame, joint)
    assert losses["loss_simple"] == 0 and losses["loss_rot"] < 2e-3
