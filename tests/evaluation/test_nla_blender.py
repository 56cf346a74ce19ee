"""Our numpy NLA crossfade equals Blender's own NLA (needs blender on PATH)."""

from __future__ import annotations

import numpy as np
import pytest

from nmb_lightning.blender import blender_executable
from nmb_lightning.blending import Schedule, Timeline
from nmb_lightning.evaluation.baselines import blender_crossfade, nla_crossfade
from nmb_lightning.motion import Character, read_clip
from nmb_lightning.motion.reconstruct import positions_of

from ..conftest import requires_shared

pytestmark = pytest.mark.skipif(
    blender_executable() is None, reason="blender is not installed (apt-get install blender)"
)


def _compare(a, b, overlap: int, schedule: Schedule) -> tuple[float, float]:
    tl = Timeline(a.n_frames, b.n_frames, overlap, "in_skel")
    w = tl.alpha(schedule)
    real = blender_crossfade(a, b, tl.tgt_s, w)
    bones = ~np.isnan(real[0, :, 0])
    assert bones.sum() >= a.n_joints // 2
    ours = positions_of(nla_crossfade(a, b, tl.tgt_s, w, "euler"))[:, bones]
    quat = positions_of(nla_crossfade(a, b, tl.tgt_s, w, "quaternion"))[:, bones]
    return float(np.abs(ours - real[:, bones]).max()), float(np.abs(quat - real[:, bones]).max())


@requires_shared
def test_numpy_crossfade_matches_blender_on_chicken(shared_data):
    folder = shared_data / "truebones" / "Chicken"
    ch = Character.from_rest_file(folder / "Chicken_TPOSE.bvh", "Chicken")
    a = ch.canonical(read_clip(folder / "Chicken_Walk.bvh")).slice(0, 90)
    b = ch.canonical(read_clip(folder / "Chicken_IdlePecking.bvh")).slice(0, 90)
    err, quat_err = _compare(a, b, 30, Schedule("ease"))
    assert err < 1e-3
    assert quat_err > err  # the quaternion variant is a different blend


def test_numpy_crossfade_matches_blender_on_the_zoo(tmp_path):
    from nmb_lightning.zoo.generate import generate_zoo

    generate_zoo(tmp_path, seed=0, frames_scale=0.3)
    ch = Character.from_rest_clip(
        read_clip(tmp_path / "Boa" / "Boa_TPOSE.bvh"),
        "Boa",
        face_tables=(str(tmp_path / "face_joints.tsv"),),
    )
    a = ch.canonical(read_clip(tmp_path / "Boa" / "__Walk.bvh"))
    b = ch.canonical(read_clip(tmp_path / "Boa" / "__Idle.bvh"))
    err, _ = _compare(a, b, 20, Schedule("linear"))
    assert err < 1e-3
