"""FK: numpy vs torch vs a per-joint reference; torch gradients; the redundant-root fix."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from nmb_lightning.motion import (
    fix_redundant_root,
    forward_kinematics,
    forward_kinematics_torch,
    load_bvh,
    parse_bvh,
)

from ..conftest import requires_shared


def _random_tree(n, rng):
    return np.array([-1] + [int(rng.integers(0, j)) for j in range(1, n)])


def _loop_fk(rot, trans, parents):
    g_r, g_p = np.empty_like(rot), np.empty_like(trans)
    for j, p in enumerate(parents):
        if p < 0:
            g_r[..., j, :, :], g_p[..., j, :] = rot[..., j, :, :], trans[..., j, :]
        else:
            g_r[..., j, :, :] = g_r[..., p, :, :] @ rot[..., j, :, :]
            g_p[..., j, :] = g_p[..., p, :] + np.einsum(
                "...ab,...b->...a", g_r[..., p, :, :], trans[..., j, :]
            )
    return g_r, g_p


def test_numpy_and_torch_fk_match_reference():
    rng = np.random.default_rng(0)
    parents = _random_tree(30, rng)
    rot = Rotation.random(2 * 7 * 30, random_state=1).as_matrix().reshape(2, 7, 30, 3, 3)
    trans = rng.normal(size=(2, 7, 30, 3))
    ref_r, ref_p = _loop_fk(rot, trans, parents)
    g_r, g_p = forward_kinematics(rot, trans, parents)
    np.testing.assert_allclose(g_r, ref_r, atol=1e-12)
    np.testing.assert_allclose(g_p, ref_p, atol=1e-12)
    t_r, t_p = forward_kinematics_torch(torch.from_numpy(rot), torch.from_numpy(trans), parents)
    np.testing.assert_allclose(t_r.numpy(), ref_r, atol=1e-12)
    np.testing.assert_allclose(t_p.numpy(), ref_p, atol=1e-12)
    # rest offsets broadcast over frames
    off = rng.normal(size=(30, 3))
    np.testing.assert_allclose(
        forward_kinematics(rot, off, parents)[1],
        _loop_fk(rot, np.broadcast_to(off, trans.shape), parents)[1],
    )


def test_torch_fk_is_differentiable():
    rng = np.random.default_rng(3)
    parents = _random_tree(6, rng)
    rot = torch.tensor(
        Rotation.random(2 * 6, random_state=2).as_matrix().reshape(2, 6, 3, 3), requires_grad=True
    )
    trans = torch.randn(2, 6, 3, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(
        lambda r, t: forward_kinematics_torch(r, t, parents)[1], (rot, trans)
    )


def test_redundant_root_fix_keeps_positions(small_bvh):
    # insert a zero-offset joint between the root and everything else (as Truebones does)
    text = small_bvh.replace(
        "  JOINT Spine",
        "  JOINT Pelvis\n  {\n  OFFSET 0 0 0\n  CHANNELS 3 Zrotation Xrotation "
        "Yrotation\n  JOINT Spine",
    ).replace("}\nMOTION", "}\n}\nMOTION")
    text = text.replace(" 10 20 30 ", " 7 8 9 10 20 30 ")
    m = parse_bvh(text)
    assert m.names[:2] == ["Hips", "Pelvis"]
    fixed = fix_redundant_root(m)
    assert fixed.names == m.names[1:] and fixed.parents[0] == -1
    np.testing.assert_allclose(fixed.global_positions(), m.global_positions()[:, 1:], atol=1e-12)
    assert fix_redundant_root(fixed) is fixed  # nothing left to fix


def test_redundant_leaf_is_dropped(small_bvh):
    text = small_bvh.replace(
        "  JOINT Spine",
        "  JOINT Stub\n  {\n  OFFSET 0 0 0\n  CHANNELS 3 "
        "Zrotation Xrotation Yrotation\n  }\n  JOINT Spine",
    )
    text = text.replace(" 10 20 30 ", " 1 2 3 10 20 30 ")
    m = parse_bvh(text)
    fixed = fix_redundant_root(m)
    assert "Stub" not in fixed.names and fixed.n_joints == m.n_joints - 1
    np.testing.assert_allclose(
        fixed.global_positions(), np.delete(m.global_positions(), 1, axis=1), atol=1e-12
    )


@requires_shared
def test_chicken_redundant_root(shared_data):
    m = load_bvh(shared_data / "truebones/Chicken/Chicken_Walk.bvh")
    fixed = fix_redundant_root(m)
    assert m.names[:2] == ["Hips", "Bip01_Pelvis"] and fixed.names[0] == "Bip01_Pelvis"
    np.testing.assert_allclose(fixed.global_positions(), m.global_positions()[:, 1:], atol=1e-9)


@pytest.mark.parametrize("frames", [1, 5])
def test_fk_single_joint(frames):
    rot = np.repeat(np.eye(3)[None, None], frames, axis=0)
    trans = np.arange(frames * 3, dtype=float).reshape(frames, 1, 3)
    np.testing.assert_allclose(forward_kinematics(rot, trans, np.array([-1]))[1], trans)


@pytest.mark.parametrize("order", ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX", "Z", "XY"])
def test_euler_to_matrix_matches_scipy(order):
    from nmb_lightning.motion.rotations import euler_to_matrix, matrix_to_euler

    angles = np.random.default_rng(0).uniform(-180, 180, size=(4, 5, len(order)))
    ref = Rotation.from_euler(order, angles.reshape(-1, len(order)), degrees=True).as_matrix()
    got = euler_to_matrix(angles, order)
    np.testing.assert_allclose(got.reshape(-1, 3, 3), ref, atol=1e-12)
    if len(order) == 3:
        back = euler_to_matrix(matrix_to_euler(got, order), order)
        np.testing.assert_allclose(back, got, atol=1e-10)
