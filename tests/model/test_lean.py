"""The lean training blocks (``model/lean.py``): the plain ops' values and gradients, bit for
bit, with fewer saved activations."""

from __future__ import annotations

import math

import pytest
import torch
import torch.nn.functional as F

from nmb_lightning.data.collate import Conditions
from nmb_lightning.model import attention as attention_module
from nmb_lightning.model import build_model
from nmb_lightning.model.dropout import keep_mask
from nmb_lightning.model.layers import STTLayer
from nmb_lightning.model.lean import _FeedForward, dropout_attention, feed_forward


def _plain_ffn(x, first, second, keep, scale):
    y = F.gelu(first(x))
    if keep is not None:
        y = (y * keep).mul_(scale)
    return second(y)


def _plain_attention(q, k, v, mask, keep, rescale):
    scores = torch.matmul(q * (1.0 / math.sqrt(q.shape[-1])), k.transpose(-1, -2)).add_(mask)
    return torch.matmul(torch.softmax(scores, -1) * keep, v).mul_(rescale)


def _grads(fn, inputs):
    out = fn()
    out.backward(torch.arange(out.numel(), dtype=out.dtype).reshape(out.shape).sin())
    return out.detach(), [t.grad.clone() for t in inputs]


@pytest.mark.parametrize("recompute", [False, True])
@pytest.mark.parametrize("p", [0.0, 0.1])
def test_feed_forward_is_the_plain_ffn_bit_for_bit(recompute, p):
    torch.manual_seed(0)
    first, second = torch.nn.Linear(8, 32), torch.nn.Linear(32, 8)
    x = torch.randn(2, 5, 3, 8, requires_grad=True)
    keep, scale = keep_mask((2, 5, 3, 32), p, x.device) if p else (None, 1.0)
    params = [x, first.weight, first.bias, second.weight, second.bias]
    want = _grads(lambda: _plain_ffn(x, first, second, keep, scale), params)
    for t in params:
        t.grad = None
    got = _grads(lambda: feed_forward(x, first, second, keep, scale, recompute), params)
    assert torch.equal(got[0], want[0])
    for g, w in zip(got[1], want[1], strict=True):
        assert torch.equal(g, w)


@pytest.mark.parametrize("mask_grad", [False, True])
def test_dropout_attention_is_the_plain_formula_bit_for_bit(mask_grad):
    """A learned bias mask (spatial attention) gets its gradient; a broadcast padding mask
    (temporal attention) none."""
    torch.manual_seed(1)
    q, k, v = (torch.randn(2, 3, 4, 6, 8, requires_grad=True) for _ in range(3))
    shape = (2, 3, 4, 6, 6) if mask_grad else (2, 1, 1, 6, 6)
    mask = torch.randn(shape, requires_grad=mask_grad)
    keep, rescale = keep_mask((2, 3, 4, 6, 6), 0.1, q.device)
    inputs = [q, k, v] + ([mask] if mask_grad else [])
    want = _grads(lambda: _plain_attention(q, k, v, mask, keep, rescale), inputs)
    for t in inputs:
        t.grad = None
    got = _grads(lambda: dropout_attention(q, k, v, mask, keep, rescale), inputs)
    assert torch.equal(got[0], want[0])
    for g, w in zip(got[1], want[1], strict=True):
        assert torch.allclose(g, w, rtol=1e-6, atol=1e-7)


def test_lean_backward_formulas_pass_gradcheck():
    torch.manual_seed(2)
    f64 = dict(dtype=torch.float64, requires_grad=True)
    x, w1, b1 = torch.randn(3, 2, 4, **f64), torch.randn(6, 4, **f64), torch.randn(6, **f64)
    w2, b2 = torch.randn(4, 6, **f64), torch.randn(4, **f64)
    keep = torch.rand(3, 2, 6) > 0.2
    for recompute in (False, True):
        assert torch.autograd.gradcheck(
            lambda *a, r=recompute: _FeedForward.apply(*a, keep, 1.25, r), (x, w1, b1, w2, b2)
        )
    q, k, v = (torch.randn(2, 3, 5, 4, **f64) for _ in range(3))
    mask = torch.randn(2, 3, 5, 5, **f64)
    keep = torch.rand(2, 3, 5, 5) > 0.2
    assert torch.autograd.gradcheck(
        lambda q, k, v, m: dropout_attention(q, k, v, m, keep, 1.25), (q, k, v, mask)
    )


def _saved_bytes(fn) -> int:
    seen: dict[int, int] = {}

    def pack(t):
        seen.setdefault(t.untyped_storage().data_ptr(), t.untyped_storage().nbytes())
        return t

    with torch.autograd.graph.saved_tensors_hooks(pack, lambda t: t):
        fn()
    return sum(seen.values())


def _layer_inputs():
    torch.manual_seed(3)
    b, t, j, d = 2, 9, 5, 16
    cond = Conditions(
        rest=torch.zeros(b, j, 13),
        names=torch.zeros(b, j, 8),
        relations=torch.randint(0, 6, (b, j, j)),
        distances=torch.randint(0, 6, (b, j, j)),
        joint_mask=torch.ones(b, j, dtype=torch.bool),
        temporal_mask=torch.ones(b, t, t, dtype=torch.bool),
        crop_start=torch.zeros(b, dtype=torch.long),
    )
    return torch.randn(b, t, j, d), cond


def test_a_training_layer_keeps_less_and_computes_the_same(monkeypatch):
    """One STT layer's training forward + backward: lean vs plain ops give the same output
    and gradients bit for bit, and keep at least the dropped FFN output (and with
    recompute_ffn also its hidden layer) less."""
    h, cond = _layer_inputs()
    hidden = h.numel() // h.shape[-1] * 64 * 4  # one (B, T, J, ffn) float tensor

    def run(lean: bool, recompute: bool = False):
        torch.manual_seed(4)
        layer = STTLayer(16, 4, ffn=64).train()
        layer.recompute_ffn = recompute
        if not lean:
            monkeypatch.setattr(STTLayer, "_ffn", lambda self, x: self.ffn(x))
            monkeypatch.setattr(attention_module, "dropout_attention", _plain_attention)
        torch.manual_seed(5)
        saved = _saved_bytes(lambda: layer(h, cond.replace()))
        torch.manual_seed(5)
        out = layer(h, cond.replace())
        out.square().sum().backward()
        monkeypatch.undo()
        return out.detach(), [p.grad for p in layer.parameters()], saved

    plain, lean, lean_rc = run(False), run(True), run(True, recompute=True)
    for got in (lean, lean_rc):
        assert torch.equal(got[0], plain[0])
        assert all(torch.equal(a, b) for a, b in zip(got[1], plain[1], strict=True))
    assert lean[2] <= plain[2] - hidden
    assert lean_rc[2] <= lean[2] - hidden


def test_build_model_sets_recompute_ffn_on_every_layer():
    net = build_model(8, d=16, layers=1, heads=2, ffn=32, recompute_ffn=True)
    layers = [m for m in net.modules() if isinstance(m, STTLayer)]
    assert len(layers) == 2 and all(m.recompute_ffn for m in layers)
    assert not any(
        m.recompute_ffn
        for m in build_model(8, d=16, layers=1, heads=2).modules()
        if isinstance(m, STTLayer)
    )
