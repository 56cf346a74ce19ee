"""Schedules, timeline, SLERP, IK and reconstruction on generated data (no model needed)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from nmb_lightning.blending import Schedule, Timeline, slerp
from nmb_lightning.motion import Character, load_bvh, read_clip
from nmb_lightning.motion.ik import kabsch, solve_ik, swing
from nmb_lightning.motion.reconstruct import (
    MODES,
    canonical_motion,
    positions_of,
    reconstruct,
    to_original_space,
)
from nmb_lightning.zoo.generate import generate_zoo


def test_schedules():
    lin = Schedule("linear").ramp(30)
    assert lin[0] == 0 and lin[-1] == 1 and np.allclose(np.diff(lin), 1 / 29)
    ease = Schedule("ease").ramp(30)
    u = np.linspace(0, 1, 30)
    assert np.allclose(ease, 0.5 * (1 - np.cos(np.pi * u)))
    e2 = Schedule("ease", 2.0).ramp(31)
    assert np.allclose(e2 + e2[::-1], 1) and np.all(np.diff(e2) >= 0)
    assert e2[5] < ease[5]  # a stronger ease starts slower
    assert np.all(Schedule("constant", value=0.3).ramp(7) == 0.3)
    with pytest.raises(ValueError, match="choose linear, ease, constant"):
        Schedule("cubic")


def test_timeline_zones_and_alpha():
    tl = Timeline(100, 80, 30, "in_skel")
    assert tl.n_out == 150 and tl.transition == (70, 100)
    a = tl.alpha(Schedule("linear"))
    assert a[:70].max() == 0 and a[100:].min() == 1 and a[70] == 0 and a[99] == 1
    z = tl.zones()
    assert z["pre"] == [0, 70] and z["post"] == [100, 150] and z["tgt"] == [70, 150]
    rt = Timeline(2, 64, 30, "retarget")
    assert rt.n_out == 64 and np.all(rt.alpha(Schedule()) == 1)
    with pytest.raises(ValueError, match="overlap 90"):
        Timeline(100, 80, 90, "in_skel")


def test_slerp_endpoints_norm_and_parallel_fallback():
    g = torch.Generator().manual_seed(0)
    v0, v1 = torch.randn(5, 64, generator=g), torch.randn(5, 64, generator=g)
    assert torch.allclose(slerp(v0, v1, torch.zeros(5)), v0, atol=1e-5)
    assert torch.allclose(slerp(v0, v1, torch.ones(5)), v1, atol=1e-5)
    e0 = torch.tensor([[1.0, 0.0]])
    e1 = torch.tensor([[0.0, 1.0]])
    mid = slerp(e0, e1, torch.tensor([0.5]))
    assert torch.allclose(mid.norm(), torch.tensor(1.0), atol=1e-6)  # on the great circle
    assert torch.allclose(slerp(e0, e0 * 2, torch.tensor([0.5])), e0 * 1.5)  # LERP


def _rot(n, seed=0):
    g = torch.Generator().manual_seed(seed)
    import roma

    return roma.rotvec_to_rotmat(torch.randn(n, 3, generator=g, dtype=torch.float64))


def test_swing_and_kabsch_solve_exact_cases():
    r = _rot(64)
    a = torch.nn.functional.normalize(torch.randn(64, 3, dtype=torch.float64), dim=-1)
    b = (r @ a[..., None])[..., 0]
    s = swing(a, b)
    assert torch.allclose((s @ a[..., None])[..., 0], b, atol=1e-9)
    assert torch.allclose(
        s @ s.transpose(-1, -2), torch.eye(3, dtype=torch.float64).expand(64, 3, 3), atol=1e-9
    )
    opp = swing(a, -a)
    assert torch.allclose((opp @ a[..., None])[..., 0], -a, atol=1e-9)
    pts = torch.randn(64, 4, 3, dtype=torch.float64)
    h = (pts[..., :, None] * (pts @ r.transpose(-1, -2))[..., None, :]).sum(1)
    assert torch.allclose(kabsch(h), r, atol=1e-9)


@pytest.fixture(scope="module")
def zoo(tmp_path_factory):
    out = tmp_path_factory.mktemp("zoo")
    generate_zoo(out, seed=0, frames_scale=0.3)
    return out


@pytest.mark.parametrize("name", ["Wolf", "Raven", "Beetle", "Boa"])
def test_reconstruction_modes_recover_exact_features(zoo, name):
    rest = read_clip(zoo / name / f"{name}_TPOSE.bvh")
    ch = Character.from_rest_clip(rest, name, face_tables=(str(zoo / "face_joints.tsv"),))
    canon, feats = ch.process(read_clip(zoo / name / "__Walk.bvh"))
    truth = canon.global_positions()[:-1]
    for mode in MODES:
        rec = reconstruct(feats, canon.parents, canon.offsets, mode)
        assert np.abs(rec.positions - truth).max() < 2e-3, mode
        m = canonical_motion(rec, canon.names, canon.parents, canon.offsets, canon.frame_time)
        assert np.abs(positions_of(m) - rec.positions).max() < 1e-9


def test_ik_from_random_init_and_with_noise():
    """Solved from noisy targets, the pose lands within the noise of the clean one."""
    parents = np.array([-1, 0, 1, 2, 0, 4, 5, 0, 7])
    offsets = np.array(
        [
            [0, 1, 0],
            [0, 0.3, 0],
            [0, 0.3, 0],
            [0, 0.2, 0],
            [0.2, -0.1, 0],
            [0, -0.4, 0],
            [0, -0.4, 0.1],
            [-0.2, -0.1, 0],
            [0, -0.4, 0],
        ],
        float,
    )
    local = _rot(20 * 9, seed=3).reshape(20, 9, 3, 3) * 1.0
    from nmb_lightning.motion import forward_kinematics

    trans = np.repeat(offsets[None], 20, 0)
    truth = forward_kinematics(local.numpy(), trans, parents)[1]
    g, pos = solve_ik(torch.from_numpy(truth), parents, offsets)
    assert np.abs(pos.numpy() - truth).max() < 1e-3
    noisy = truth + np.random.default_rng(0).normal(0, 0.01, truth.shape)
    _, pos = solve_ik(torch.from_numpy(noisy), parents, offsets, refine_steps=30)
    assert np.abs(pos.numpy() - truth).mean() < 0.02


def test_ik_on_a_snakes_chain_with_short_target_bones_moves_as_smoothly_as_its_targets():
    """A 20-bone chain whose smoothly slithering targets have bones 7 % shorter than the
    skeleton's (a generated snake): the default solve is as smooth as the targets and stays
    near them; aiming each bone from its solved start (reach 1, the old solve) flips bones
    between frames."""
    n_b, length, frames = 20, 0.172, 60
    parents = np.arange(-1, n_b)
    offsets = np.zeros((n_b + 1, 3))
    offsets[1:, 2] = length
    targets = np.zeros((frames, n_b + 1, 3))
    for f in range(frames):
        ang = 0.6 * np.sin(0.15 * f + 0.5 * np.arange(n_b))
        bones = 0.93 * length * np.stack([np.sin(ang), 0 * ang, np.cos(ang)], -1)
        targets[f, 1:] = np.cumsum(bones, 0)

    def jerk(x):
        return np.linalg.norm(np.diff(x.reshape(frames, -1), n=3, axis=0), axis=-1).mean()

    t = torch.from_numpy(targets)
    _, pos = solve_ik(t, parents, offsets)
    assert jerk(pos.numpy()) < 1.5 * jerk(targets)
    assert np.linalg.norm(pos.numpy() - targets, axis=-1).mean() < 0.1
    _, reach1 = solve_ik(t, parents, offsets, reach=1.0)
    assert jerk(reach1.numpy()) > 10 * jerk(targets)


def test_original_space_export_recanonicalises_to_the_same_features(zoo, tmp_path):
    name = "Pony"  # raw units ~120, faces -135°, with position channels
    rest = read_clip(zoo / name / f"{name}_TPOSE.bvh")
    ch = Character.from_rest_clip(rest, name, face_tables=(str(zoo / "face_joints.tsv"),))
    canon, feats = ch.process(read_clip(zoo / name / "__Run.bvh"))
    rec = reconstruct(feats, canon.parents, canon.offsets, "hybrid")
    m = canonical_motion(rec, canon.names, canon.parents, canon.offsets, canon.frame_time)
    r = ch
    orig = to_original_space(m, r.raw_offsets, r.global_rotations, r.facing, r.scale, r.ground)
    from nmb_lightning.motion import save_bvh

    save_bvh(orig, tmp_path / "orig.bvh")
    back = ch.features(read_clip(tmp_path / "orig.bvh"))
    assert back.shape == (len(feats) - 1, *feats.shape[1:])
    assert np.abs(back[..., :3] - feats[:-1, :, :3]).max() < 1e-3  # positions
    assert np.abs(back[..., 3:9] - feats[:-1, :, 3:9]).max() < 1e-3  # rotations
    raw_size = np.ptp(load_bvh(zoo / name / "__Run.bvh").global_positions()[..., 1])
    assert abs(np.ptp(positions_of(orig)[..., 1]) - raw_size) / raw_size < 0.05


def test_committed_groundtruth_report_rebuilds_from_its_records():
    """reports/blend_groundtruth.md is exactly what its committed JSON records render to."""
    from nmb_lightning.evaluation.groundtruth import markdown

    root = Path(__file__).resolve().parents[2] / "reports"
    records = [
        json.loads((root / "blend_groundtruth" / f"{n}.json").read_text())
        for n in ("gt100", "gt20_ddim", "gt20_even")
    ]
    assert markdown(records) + "\n" == (root / "blend_groundtruth.md").read_text()


def test_a_zoo_file_blended_outside_its_cache_finds_the_zoos_tables(zoo, tmp_path, monkeypatch):
    """A BVH of a generated zoo, given by path: its folder's dataset tables (face joints,
    groups) are the zoo root's, so it prepares without face_joints= and gives the features
    the zoo's own cache holds for it, through preprocessing's own ingest path, each of the
    folder's files read once."""
    import nmb_lightning.blending.subjects as subjects_mod
    import nmb_lightning.data.preprocess as prep_mod
    import nmb_lightning.motion as motion_mod
    from nmb_lightning.blending.subjects import load_subject
    from nmb_lightning.data.cache import open_cache
    from nmb_lightning.data.preprocess import preprocess

    preprocess(zoo, tmp_path / "cache", embedder="zeros", character="Chick", progress=False)
    cache = open_cache(tmp_path / "cache")
    reads: list[str] = []

    def counted(path, *a, **k):
        reads.append(Path(path).name)
        return read_clip(path, *a, **k)

    monkeypatch.setattr(prep_mod, "read_clip", counted)
    monkeypatch.setattr(motion_mod, "read_clip", counted)
    monkeypatch.setattr(subjects_mod, "read_clip", counted)
    sub = load_subject(
        str(zoo / "Chick" / "__Attack.bvh"), None, names_dir=tmp_path / "side",
        embedder="zeros",
    )  # fmt: skip
    rec = cache.characters["Chick"]
    assert sub.character.group == rec.group == "bipeds"
    assert sub.character.face_joints == rec.face_joints
    clip = next(c for c in cache.clips["Chick"] if c.source == "Chick/__Attack.bvh")
    assert clip.n_frames == sub.n_frames  # one slice: the whole clip
    np.testing.assert_allclose(sub.features, cache.load_clip("Chick", clip.stem), atol=1e-5)
    assert sorted(reads) == sorted(p.name for p in (zoo / "Chick").glob("*.bvh"))
