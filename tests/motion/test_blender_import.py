"""Our BVH files open in Blender's own importer with the same joint positions (needs blender)."""

from __future__ import annotations

import numpy as np
import pytest

from nmb_lightning.blender import blender_executable, import_bvh_in_blender
from nmb_lightning.motion import Character, parse_bvh, read_clip, save_bvh

from ..conftest import SMALL_BVH, requires_shared

pytestmark = pytest.mark.skipif(
    blender_executable() is None, reason="blender is not installed (apt-get install blender)"
)


def _check(motion, path, frames):
    save_bvh(motion, path)
    got = import_bvh_in_blender(path, frames)
    pos = motion.global_positions()
    bones = set(got["bones"])
    assert bones <= set(motion.names) and len(bones) >= motion.n_joints // 2
    assert got["frame_range"] == [1.0, float(motion.n_frames)]
    for f in frames:
        for name, head in got["heads"][str(f)].items():
            np.testing.assert_allclose(head, pos[f, motion.names.index(name)], atol=1e-4)


def test_small_motion_opens_in_blender(tmp_path):
    _check(parse_bvh(SMALL_BVH), tmp_path / "small.bvh", [0, 1])


@requires_shared
def test_canonical_chicken_opens_in_blender(shared_data, tmp_path):
    folder = shared_data / "truebones/Chicken"
    chicken = Character.from_rest_file(folder / "Chicken_TPOSE.bvh", "Chicken")
    canon = chicken.canonical(read_clip(folder / "Chicken_Walk.bvh"))
    _check(canon, tmp_path / "walk.bvh", [0, 33, 89])


def test_reconstructed_blend_output_opens_in_blender(tmp_path):
    """What the blend CLI writes (IK reconstruction, canonical and original space) imports."""
    from nmb_lightning.motion.reconstruct import canonical_motion, reconstruct, to_original_space
    from nmb_lightning.zoo.generate import generate_zoo

    zoo = tmp_path / "zoo"
    generate_zoo(zoo, seed=0, frames_scale=0.3)
    rest = read_clip(zoo / "Wolf" / "Wolf_TPOSE.bvh")
    ch = Character.from_rest_clip(rest, "Wolf", face_tables=(str(zoo / "face_joints.tsv"),))
    canon, feats = ch.process(read_clip(zoo / "Wolf" / "__Run.bvh"))
    rec = reconstruct(feats, canon.parents, canon.offsets, "hybrid")
    m = canonical_motion(rec, canon.names, canon.parents, canon.offsets, canon.frame_time)
    _check(m, tmp_path / "blend.bvh", [0, 10])
    r = ch
    orig = to_original_space(m, r.raw_offsets, r.global_rotations, r.facing, r.scale, r.ground)
    _check(orig, tmp_path / "blend_original.bvh", [0, 10])
