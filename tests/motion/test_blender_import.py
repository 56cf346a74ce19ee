"""Our BVH files open in Blender's own importer with the same joint positions (needs blender)."""

from __future__ import annotations

import numpy as np
import pytest

from nmb_lightning.blender import blender_executable, import_bvh_in_blender
from nmb_lightning.motion import Character, parse_bvh, read_clip, save_bvh

from ..conftest import SMALL_BVH, requires_shared

pytestmark = pytest.mark.skipif(blender_executable() is None,
                                reason="blender is not installed (apt-get install blender)")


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
