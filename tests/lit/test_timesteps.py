"""The recipe's low-t timestep share: training draws it, validation stays the paper's uniform t."""

from __future__ import annotations

import pytest
import torch

from nmb_lightning.lit import NMBLitModule
from nmb_lightning.model import build_model


def _module(**kw) -> NMBLitModule:
    net = build_model(8, d=16, layers=1, heads=2, ffn=32)
    return NMBLitModule(net, optimizer=lambda p: torch.optim.AdamW(p, lr=1e-3), **kw)


def test_low_t_share_of_training_timesteps():
    m = _module(low_t_fraction=0.25, low_t_steps=10)
    t = m._timesteps(20000, "cpu", torch.Generator().manual_seed(0), train=True)
    uniform = m._timesteps(20000, "cpu", torch.Generator().manual_seed(0), train=False)
    low = (t < 10).float().mean().item()
    # 25 % from [0, 10) plus the uniform draw's own 10 % of the other 75 %
    assert low == pytest.approx(0.25 + 0.75 * 0.10, abs=0.01)
    assert (uniform < 10).float().mean().item() == pytest.approx(0.10, abs=0.01)
    assert int(t.max()) == 99 and int(t.min()) == 0


def test_default_is_the_papers_uniform_draw():
    a = _module()._timesteps(64, "cpu", torch.Generator().manual_seed(3), train=True)
    b = torch.randint(0, 100, (64,), generator=torch.Generator().manual_seed(3))
    assert torch.equal(a, b)  # same draw as before the option existed: old runs repeat


def test_bad_low_t_settings_name_the_problem():
    with pytest.raises(ValueError, match="low_t_fraction must be in"):
        _module(low_t_fraction=1.5)
    with pytest.raises(ValueError, match="low_t_steps in"):
        _module(low_t_steps=0)
