"""The networks: shapes, masking (padding changes nothing), options and ablations."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from nmb_lightning.data.collate import Sample, collate_motion
from nmb_lightning.model import build_model
from nmb_lightning.model.embedding import sinusoidal
from nmb_lightning.motion import Skeleton


def _item(n_joints: int, n_frames: int, seed: int, dim: int = 16) -> Sample:
    rng = np.random.default_rng(seed)
    parents = np.array([-1] + [int(rng.integers(0, j)) for j in range(1, n_joints)])
    skel = Skeleton([str(i) for i in range(n_joints)], parents, np.ones((n_joints, 3)))
    return Sample(
        motion=rng.normal(size=(n_frames, n_joints, 13)).astype(np.float32),
        rest=rng.normal(size=(n_joints, 13)).astype(np.float32),
        names=rng.normal(size=(n_joints, dim)).astype(np.float32),
        mean=np.zeros((n_joints, 13), np.float32),
        std=np.ones((n_joints, 13), np.float32),
        relations=skel.relations(),
        distances=skel.distances(),
        crop_start=3,
        character=f"c{seed}",
        clip=f"c{seed}_0",
    )


@pytest.fixture(scope="module")
def tiny():
    torch.manual_seed(0)
    return build_model(16, d=32, layers=2, heads=4, ffn=64).eval()


def _run(model, batch, t=None, z=None):
    cond = batch.condition()
    t = torch.full((len(batch),), 7) if t is None else t
    z = model.encode(batch.motion, cond) if z is None else z
    return model(batch.motion, t, cond, z), z


def test_shapes(tiny):
    batch = collate_motion([_item(6, 10, 0), _item(9, 12, 1)])
    out, z = _run(tiny, batch)
    assert out.shape == (2, 12, 9, 13) and z.shape == (2, 13, 32)
    assert torch.isfinite(out).all()


def test_padding_changes_nothing(tiny):
    """A sample's outputs are the same alone or batched with a larger skeleton / longer clip."""
    a, big = _item(6, 10, 0), _item(11, 14, 1)
    alone, z_alone = _run(tiny, collate_motion([a]))
    padded, z_pad = _run(tiny, collate_motion([a, big]))
    torch.testing.assert_close(padded[0, :10, :6], alone[0], atol=1e-5, rtol=1e-4)
    torch.testing.assert_close(z_pad[0, :11], z_alone[0], atol=1e-5, rtol=1e-4)


def test_semantic_code_matters(tiny):
    batch = collate_motion([_item(6, 10, 0)])
    out, z = _run(tiny, batch)
    other, _ = _run(tiny, batch, z=torch.randn_like(z))
    assert (out - other).abs().max() > 1e-3


@pytest.mark.parametrize(
    "options",
    [
        dict(kind="anytop"),
        dict(modulation="after"),
        dict(bias_form="standard"),
        dict(head_depth=0),
        dict(shared_tables=True),
        dict(ablation="wo_rot"),
        dict(ablation="wo_vel", ablation_target="both"),
        dict(pool="virtual", virtual_joints=3),
        dict(encoder_positions="local"),
    ],
)
def test_variants_run(options):
    model = build_model(16, d=32, layers=1, heads=4, ffn=64, **options).eval()
    batch = collate_motion([_item(5, 8, 2)])
    cond = batch.condition()
    z = model.encode(batch.motion, cond)
    assert (z is None) == (options.get("kind") == "anytop")
    assert model(batch.motion, torch.tensor([3]), cond, z).shape == (1, 8, 5, 13)


def test_virtual_joint_pool_is_padding_invariant():
    """The released default encoder: learned tokens join spatial attention; the codes of a
    sample do not depend on the other skeletons of its batch."""
    torch.manual_seed(0)
    m = build_model(16, d=32, layers=2, heads=4, ffn=64, pool="virtual", virtual_joints=3).eval()
    assert m.encoder.head[0].in_features == 96
    assert m.encoder.layers[0].spatial.tables.rel_q.shape[0] == 8
    a, big = _item(6, 10, 0), _item(11, 14, 1)
    _, z_alone = _run(m, collate_motion([a]))
    _, z_pad = _run(m, collate_motion([a, big]))
    torch.testing.assert_close(z_pad[0, :11], z_alone[0], atol=1e-5, rtol=1e-4)
    with pytest.raises(ValueError, match="pool must be one of"):
        build_model(16, pool="attention")


def test_encoder_reads_the_crop_offset_unless_local():
    torch.manual_seed(0)
    m = build_model(16, d=32, layers=1, ffn=64).eval()
    batch = collate_motion([_item(5, 8, 2)])
    cond = batch.condition()
    shifted = cond.replace(crop_start=cond.crop_start + 7)
    assert (m.encode(batch.motion, cond) - m.encode(batch.motion, shifted)).abs().max() > 1e-3
    m.encoder.positions = "local"
    torch.testing.assert_close(m.encode(batch.motion, cond), m.encode(batch.motion, shifted))


def test_ablation_removes_slots_from_the_encoder_input():
    m = build_model(16, d=32, layers=1, ffn=64, ablation="wo_rot")
    assert m.encoder.embed.joint.in_features == 7 and m.decoder.embed.joint.in_features == 13
    m = build_model(16, d=32, layers=1, ffn=64, ablation="wo_vel")
    assert m.encoder.embed.joint.in_features == 10
    x = collate_motion([_item(5, 8, 2)])
    cond = x.condition()
    m.eval()
    z1 = m.encode(x.motion, cond)
    moved = x.motion.clone()
    moved[..., 9:12] += 5.0  # velocities are invisible to a wo_vel encoder
    torch.testing.assert_close(m.encode(moved, cond), z1)
    m = build_model(16, d=32, layers=1, ffn=64, ablation="only_rot").eval()
    assert m.encoder.embed.joint.in_features == 6
    moved = x.motion.clone()
    moved[..., [0, 1, 2, 9, 10, 11, 12]] += 5.0  # all but rotations: invisible to only_rot
    torch.testing.assert_close(m.encode(moved, cond), m.encode(x.motion, cond))
    assert (
        build_model(16, d=32, layers=1, ffn=64, ablation="only_vel").encoder.embed.joint.in_features
        == 3
    )
    with pytest.raises(ValueError, match="unknown feature ablation"):
        build_model(16, ablation="wo_everything")


def test_sinusoidal_layout():
    e = sinusoidal(torch.tensor([0, 1, 5]), 8)
    assert e.shape == (3, 8)
    torch.testing.assert_close(e[0], torch.tensor([1.0] * 4 + [0.0] * 4))
    assert e[2, 0] == pytest.approx(np.cos(5.0)) and e[2, 4] == pytest.approx(np.sin(5.0))


def test_the_denoiser_traces_for_torch_compile_as_one_graph(tiny):
    """``compile=true`` compiles the decoder: the per-batch masks' cache must not break the
    graph (the inference-mode query did, once in every layer)."""
    batch = collate_motion([_item(6, 10, 0), _item(9, 12, 1)])
    cond = batch.condition()
    t = torch.full((2,), 7)
    z = tiny.encode(batch.motion, cond)
    explained = torch._dynamo.explain(tiny)(batch.motion, t, cond, z)
    assert explained.graph_break_count == 0, explained.break_reasons
    assert explained.graph_count == 1
