"""The recipe's LR schedule and EMA: the rates and averages they promise, on real optimisers."""

from __future__ import annotations

import math
import pickle

import pytest
import torch

from nmb_lightning.lit.ema import _warmup_ema
from nmb_lightning.lit.schedules import lr_schedule


def _rates(kind: str, steps: int, **kw) -> list[float]:
    opt = torch.optim.SGD([torch.nn.Parameter(torch.zeros(1))], lr=1.0)
    sched = lr_schedule(opt, kind=kind, **kw)
    out = []
    for _ in range(steps):
        out.append(opt.param_groups[0]["lr"])
        opt.step()
        sched.step()
    return out


def test_cosine_warms_up_then_decays_to_the_floor():
    r = _rates("cosine", 100, warmup_steps=10, total_steps=100, min_lr_ratio=0.1)
    assert r[0] == pytest.approx(0.1) and r[9] == pytest.approx(1.0)
    assert all(a >= b for a, b in zip(r[9:], r[10:], strict=False))  # monotone after the warm-up
    assert r[55] == pytest.approx(0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * 0.5)))
    assert r[-1] == pytest.approx(0.1, abs=1e-3)


def test_step_kind_is_the_released_step_decay():
    assert _rates("step", 5, step_size=2, gamma=0.5) == [1.0, 1.0, 0.5, 0.5, 0.25]


def test_cosine_scheduler_pickles_and_bad_settings_name_the_problem():
    opt = torch.optim.SGD([torch.nn.Parameter(torch.zeros(1))], lr=1.0)
    pickle.dumps(lr_schedule(opt, kind="cosine", total_steps=10).state_dict())
    with pytest.raises(ValueError, match="warmup_steps=50"):
        lr_schedule(opt, kind="cosine", warmup_steps=50, total_steps=20)
    with pytest.raises(ValueError, match="unknown kind 'linear'"):
        lr_schedule(opt, kind="linear")


def test_warmup_ema_follows_early_weights_and_reaches_the_decay():
    avg, cur = torch.zeros(3), torch.ones(3)
    # first update (n=0): decay 1/10 -> 90 % of the current weights
    first = _warmup_ema(avg, cur, torch.tensor(0), decay=0.999)
    assert torch.allclose(first, torch.full((3,), 0.9))
    # late updates use the full decay
    late = _warmup_ema(avg, cur, torch.tensor(10**6), decay=0.99)
    assert torch.allclose(late, torch.full((3,), 0.01))


def test_a_short_warmup_ema_run_forgets_its_initial_weights():
    """Over 1000 updates toward a constant, a fixed 0.999 average keeps ~37 % of the start;
    the warmed-up one keeps almost none (why the recipe's short runs can use EMA)."""
    avg = torch.zeros(1)
    fixed = torch.zeros(1)
    for n in range(1000):
        avg = _warmup_ema(avg, torch.ones(1), torch.tensor(n), decay=0.999)
        fixed = fixed * 0.999 + 0.001
    assert 1 - float(fixed) == pytest.approx(0.999**1000, rel=1e-3)
    assert 1 - float(avg) < 0.05


def test_integer_buffers_are_never_averaged():
    """Averaging int64 slot indices and casting back can truncate (x*d + x*(1-d) < x); the
    in-run validation of an EMA run then saw scrambled features (val/loss 3.4 against 1.2)."""
    slots = torch.arange(13)
    for n in range(2000):
        out = _warmup_ema(slots, slots.clone(), torch.tensor(n), decay=0.9999)
        assert out.dtype == torch.int64 and torch.equal(out, slots)
