"""The 13-feature representation: the AnyTop conformance array, canonicalisation, decoding."""

from __future__ import annotations

import numpy as np
import pytest

from nmb_lightning.motion import (
    HML_AVG_BONELEN,
    Character,
    bvh_to_features,
    choose_rest_file,
    facing_rotations,
    local_rotations_from_features,
    positions_from_features,
    positions_from_rotations,
    read_clip,
    split_ranges,
)
from nmb_lightning.motion.rotations import IDENTITY_6D, matrix_to_6d, sixd_to_matrix

from ..conftest import requires_shared


@requires_shared
def test_matches_anytop_processed_array(shared_data):
    feats = bvh_to_features(
        shared_data / "truebones/Scorpion/Scorpion___SlowForward_839.bvh", canonicalize=False
    )
    ref = np.load(shared_data / "anytop_processed/Scorpion___SlowForward_837.npy")
    assert feats.dtype == np.float64 and feats.shape == ref.shape == (79, 63, 13)
    assert np.abs(feats[..., :12] - ref[..., :12]).max() <= 1e-4
    np.testing.assert_array_equal(feats[..., 12], ref[..., 12])
    assert ref[..., 12].sum() > 100  # the contact comparison is not vacuous


@requires_shared
def test_processed_clip_decodes_to_its_positions(shared_data):
    path = shared_data / "truebones/Goat/Goat___HeadButt_395.bvh"
    motion = read_clip(path)
    feats = bvh_to_features(path, canonicalize=False)
    pos = motion.global_positions()[:-1]
    np.testing.assert_allclose(positions_from_features(feats, pos[0, 0, [0, 2]]), pos, atol=1e-9)
    np.testing.assert_allclose(
        positions_from_rotations(feats, motion.parents, motion.offsets, pos[0, 0, [0, 2]]),
        pos,
        atol=1e-9,
    )


@requires_shared
@pytest.mark.parametrize(
    "clip", ["Chicken_Walk", "Chicken_EggLaying", "Chicken_IdlePecking", "Chicken_TPOSE"]
)
def test_chicken_canonicalisation(shared_data, clip):
    folder = shared_data / "truebones/Chicken"
    character = Character.from_rest_file(folder / "Chicken_TPOSE.bvh", "Chicken")
    canon = character.canonical(read_clip(folder / f"{clip}.bvh"))
    pos = canon.global_positions()
    # facing +Z at frame 0
    face = facing_rotations(pos[0], list(character.face_joints))
    assert abs(np.degrees(np.arctan2(face[0, 2], face[0, 0]))) < 1.0
    # scale and ground
    assert np.linalg.norm(canon.offsets[1:], axis=-1).mean() == pytest.approx(
        HML_AVG_BONELEN, abs=1e-6
    )
    assert np.allclose(pos[0, 0, [0, 2]], 0)
    rest_pos = character.canonical(read_clip(folder / "Chicken_TPOSE.bvh")).global_positions()
    assert rest_pos[..., 1].min() == pytest.approx(0, abs=1e-9)
    # decoding reproduces the canonical positions, by both paths
    feats = character.features(read_clip(folder / f"{clip}.bvh"))
    assert feats.shape == (canon.n_frames - 1, 40, 13)
    np.testing.assert_allclose(positions_from_features(feats), pos[:-1], atol=1e-5)
    np.testing.assert_allclose(
        positions_from_rotations(feats, canon.parents, canon.offsets), pos[:-1], atol=1e-5
    )
    # API default: rest clip found beside the file
    np.testing.assert_allclose(bvh_to_features(folder / f"{clip}.bvh"), feats)


@requires_shared
def test_chicken_shape_is_preserved(shared_data):
    """Canonicalisation is a rigid motion plus a uniform scale of the clip (rest bones)."""
    folder = shared_data / "truebones/Chicken"
    character = Character.from_rest_file(folder / "Chicken_TPOSE.bvh", "Chicken")
    raw = read_clip(folder / "Chicken_Walk.bvh")
    raw_pos = raw.global_positions()
    pos = character.canonical(raw).global_positions()
    d_raw = np.linalg.norm(raw_pos[:, :, None] - raw_pos[:, None], axis=-1) * character.scale
    d_can = np.linalg.norm(pos[:, :, None] - pos[:, None], axis=-1)
    assert np.abs(d_raw - d_can).max() < 1e-5


@requires_shared
def test_rest_pose_rotations_are_identity(shared_data):
    folder = shared_data / "truebones/Chicken"
    character = Character.from_rest_file(folder / "Chicken_TPOSE.bvh", "Chicken")
    feats = character.features(read_clip(folder / "Chicken_TPOSE.bvh"))
    np.testing.assert_allclose(feats[0, 1:, 3:9], np.broadcast_to(IDENTITY_6D, (39, 6)), atol=1e-9)


def test_six_d_round_trip_and_rotation_decoding():
    from scipy.spatial.transform import Rotation

    mats = Rotation.random(50, random_state=0).as_matrix()
    np.testing.assert_allclose(sixd_to_matrix(matrix_to_6d(mats)), mats, atol=1e-12)
    feats = np.zeros((50, 3, 13))
    feats[:, 1, 3:9] = matrix_to_6d(mats)  # joint 1 carries the root's rotation
    feats[:, 2, 3:9] = IDENTITY_6D
    rots = local_rotations_from_features(feats, np.array([-1, 0, 1]))
    np.testing.assert_allclose(rots[:, 0], mats, atol=1e-12)
    np.testing.assert_allclose(rots[:, 1:], np.broadcast_to(np.eye(3), (50, 2, 3, 3)))


@pytest.mark.parametrize(
    ("frames", "expected"),
    [
        (40, [(0, 40)]),
        (240, [(0, 240)]),
        (241, [(0, 200), (200, 241)]),
        (441, [(0, 200), (200, 400), (400, 441)]),
        (640, [(0, 200), (200, 400), (400, 640)]),
    ],
)
def test_split_ranges(frames, expected):
    assert split_ranges(frames) == expected


def test_choose_rest_file(tmp_path):
    from pathlib import Path

    assert choose_rest_file([Path("b/Walk.bvh"), Path("b/Chicken_TPOSE.bvh")]).name == (
        "Chicken_TPOSE.bvh"
    )
    assert choose_rest_file([Path("b/Walk.bvh"), Path("b/__Idle2.bvh")]).name == "__Idle2.bvh"
    assert choose_rest_file([Path("b/Walk.bvh"), Path("b/Attack.bvh")]).name == "Attack.bvh"
    with pytest.raises(ValueError):
        choose_rest_file([])
