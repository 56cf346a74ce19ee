"""The fused eval path of attention equals the plain formula for both mask layouts."""

from __future__ import annotations

import math

import pytest
import torch

from nmb_lightning.model.attention import attend


@pytest.mark.parametrize("mask_shape", [(2, 1, 1, 9, 9), (1, 1, 1, 9, 9), (2, 5, 4, 9, 9)])
def test_fused_attention_matches_the_formula(mask_shape):
    g = torch.Generator().manual_seed(0)
    q, k, v = (torch.randn(2, 5, 4, 9, 8, generator=g) for _ in range(3))
    mask = torch.randn(mask_shape, generator=g)
    mask[..., 6:] = -1e9
    ref = torch.softmax(q @ k.transpose(-1, -2) / math.sqrt(8) + mask, -1) @ v
    got = attend(q, k, v, mask, 0.1, training=False)
    assert got.shape == ref.shape
    assert torch.allclose(got, ref, atol=1e-5)
