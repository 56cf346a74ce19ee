"""BVH reader and writer on real files and on every quirk the reader promises to handle."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from nmb_lightning.motion import BVHError, Motion, format_bvh, load_bvh, parse_bvh, save_bvh
from nmb_lightning.motion.motion import rotation_order

from ..conftest import SHARED_DATA, requires_shared, shared_bvh_files

ALL_FILES = shared_bvh_files()
IDS = [str(p.relative_to(SHARED_DATA)) for p in ALL_FILES]


def _scipy_fk(motion: Motion, values: np.ndarray) -> np.ndarray:
    """Reference FK straight from the raw channel columns, with scipy Rotation objects."""
    glob_r: list[Rotation] = []
    glob_p: list[np.ndarray] = []
    col = 0
    for j, chans in enumerate(motion.channels):
        trans = np.repeat(motion.offsets[j][None], len(values), axis=0)
        rot_cols = []
        for c in chans:
            if c.endswith("position"):
                trans[:, "XYZ".index(c[0])] = values[:, col]
            else:
                rot_cols.append(col)
            col += 1
        order = rotation_order(chans)
        local = (
            Rotation.from_euler(order, values[:, rot_cols], degrees=True)
            if order
            else Rotation.identity(len(values))
        )
        p = motion.parents[j]
        if p < 0:
            glob_r.append(local)
            glob_p.append(trans)
        else:
            glob_r.append(glob_r[p] * local)
            glob_p.append(glob_p[p] + glob_r[p].apply(trans))
    return np.stack(glob_p, axis=1)


def _raw_values(path) -> np.ndarray:
    lines = path.read_text().splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.strip().lower().startswith("frame time"))
    return np.loadtxt([ln for ln in lines[k + 1 :] if ln.strip()], ndmin=2)


@requires_shared
@pytest.mark.parametrize("path", ALL_FILES, ids=IDS)
def test_real_file_fk_matches_scipy(path):
    motion = load_bvh(path)
    values = _raw_values(path)
    assert motion.n_frames == len(values)
    np.testing.assert_allclose(
        motion.global_positions(), _scipy_fk(motion, values), atol=1e-8, rtol=1e-9
    )


@requires_shared
@pytest.mark.parametrize("path", ALL_FILES, ids=IDS)
def test_real_file_round_trip_is_lossless(path, tmp_path):
    motion = load_bvh(path)
    out = tmp_path / "copy.bvh"
    save_bvh(motion, out)
    again = load_bvh(out)
    assert again.names == motion.names
    np.testing.assert_array_equal(again.parents, motion.parents)
    np.testing.assert_allclose(again.offsets, motion.offsets, atol=1e-6)
    np.testing.assert_allclose(again.rotations, motion.rotations, atol=1e-6)
    assert again.frame_time == pytest.approx(motion.frame_time, rel=1e-9)
    np.testing.assert_allclose(again.global_positions(), motion.global_positions(), atol=1e-5)


@requires_shared
def test_real_file_quirks(shared_data):
    chicken = load_bvh(shared_data / "truebones/Chicken/Chicken_TPOSE.bvh")  # CRLF, 6 ch/joint
    assert chicken.names[:2] == ["Hips", "Bip01_Pelvis"] and chicken.n_frames == 3
    assert all(len(c) == 6 for c in chicken.channels if c)
    scorpion = load_bvh(shared_data / "truebones/Scorpion/Scorpion___SlowForward_839.bvh")
    assert scorpion.n_joints == 63  # 50 joints + 13 named End Sites
    assert scorpion.names[10] == "Bip01_TailNub"  # from `End Site #name: Bip01_TailNub`
    assert scorpion.names[11:13] == ["Bip01_SpineR", "Bip01_SpineL"]  # End Sites before JOINTs
    assert scorpion.parents[11] == scorpion.parents[12] == 1  # several End Sites under a joint
    cmu = load_bvh(shared_data / "humanoid/01_01.bvh")  # Frame Time .0083333, Frames:<TAB>
    assert cmu.frame_time == pytest.approx(0.0083333) and cmu.n_frames == 2752
    mixamo = load_bvh(shared_data / "humanoid/test_freebvh.bvh")
    assert mixamo.names[0] == "mixamorig:Hips"  # ':' in names
    crab = load_bvh(shared_data / "truebones/Crab/Crab-dance-long.bvh")
    assert "DEF_BN_Eye_L_03_end_end" in crab.names  # unnamed non-zero End Site -> <parent>_end


def test_small_file_structure(small_bvh):
    m = parse_bvh(small_bvh, "small.bvh")
    assert m.names == ["Hips", "Spine", "Head", "Leg", "Leg_end"]
    np.testing.assert_array_equal(m.parents, [-1, 0, 1, 0, 3])
    assert m.channels[2] == () and rotation_order(m.channels[1]) == "ZXY"
    np.testing.assert_allclose(m.root_translation[1], [0, 1.1, 0])
    expected = Rotation.from_euler("ZXY", [10, 20, 30], degrees=True).as_matrix()
    np.testing.assert_allclose(m.rotations[0, 1], expected, atol=1e-12)


def test_whitespace_variants_parse_identically(small_bvh):
    base = parse_bvh(small_bvh)
    variants = [
        small_bvh.replace("\n", "\r\n"),
        small_bvh.replace("  ", "\t"),
        small_bvh.replace("Frames: 2", "Frames:\t2").replace("0.0333333", ".0333333"),
        small_bvh.replace("JOINT Spine\n  {", "JOINT Spine {"),
        small_bvh + "\n\n",
    ]
    for text in variants:
        m = parse_bvh(text)
        assert m.names == base.names
        np.testing.assert_allclose(m.global_positions(), base.global_positions())


def test_zero_end_site_dropped_and_any_channel_order(small_bvh):
    text = small_bvh.replace("OFFSET 0 -1 0", "OFFSET 0 0 0").replace(
        "CHANNELS 3 Xrotation Yrotation Zrotation",
        "CHANNELS 6 Zrotation Yposition Xrotation Xposition Yrotation Zposition",
    )
    text = text.replace("10 20 30 5 5 5\n", "10 20 30 5 0.5 5 0.1 5 0.2\n")
    m = parse_bvh(text)
    assert m.names == ["Hips", "Spine", "Head", "Leg"]
    np.testing.assert_allclose(m.translations[0, 3], [0.1, 0.5, 0.2])
    assert rotation_order(m.channels[3]) == "ZXY"


def test_writer_euler_order_choice(small_bvh, tmp_path):
    m = parse_bvh(small_bvh)
    save_bvh(m, tmp_path / "zyx.bvh", euler_order="ZYX", frame_time=0.05)
    again = load_bvh(tmp_path / "zyx.bvh")
    assert all(rotation_order(c) == "ZYX" for c in again.channels if rotation_order(c))
    assert again.frame_time == pytest.approx(0.05)
    np.testing.assert_allclose(again.rotations, m.rotations, atol=1e-9)
    text = (tmp_path / "zyx.bvh").read_text()
    assert "End Site #name: Head" in text and "End Site #name: Leg_end" in text


# --- malformed files: one BVHError naming file, line and problem ------------------------------
def _bad_cases(t: str) -> list[tuple[str, str, str, int | None]]:
    hier_end = t.index("MOTION")
    return [
        ("empty", "", "file is empty", None),
        ("blank", "\n \n", "file is empty", None),
        ("no_hierarchy", t.replace("HIERARCHY", "HEIRARCHY"), "expected 'HIERARCHY'", 1),
        (
            "truncated_hierarchy",
            t[: t.index("  JOINT Leg")] + t[hier_end:],
            "truncated hierarchy",
            None,
        ),
        ("ends_in_hierarchy", t[: t.index("  JOINT Leg")], "ends inside", None),
        ("no_motion", t[:hier_end], "no MOTION", None),
        ("unbalanced", t.replace("}\nMOTION", "}\n}\nMOTION"), "unbalanced '}'", 25),
        ("bad_offset_number", t.replace("OFFSET 0.2 -1 0", "OFFSET 0.2 -1x 0"), "bad number", 17),
        ("offset_count", t.replace("OFFSET 0.2 -1 0", "OFFSET 0.2 -1"), "OFFSET needs 3", 17),
        ("nan_offset", t.replace("OFFSET 0.2 -1 0", "OFFSET nan -1 0"), "non-finite", 17),
        (
            "unknown_channel",
            t.replace("Xrotation Yrotation Zrotation", "Xrotation Yrotation Wrot"),
            "unknown channel name 'Wrot'",
            18,
        ),
        (
            "channel_count",
            t.replace("CHANNELS 3 Zrotation", "CHANNELS 4 Zrotation"),
            "declares 4 channels but names 3",
            9,
        ),
        (
            "dup_channel",
            t.replace("Xrotation Yrotation Zrotation", "Xrotation Xrotation Zrotation"),
            "listed twice",
            18,
        ),
        (
            "value_count",
            t.replace("0 1.1 0 5 0 0 10 20 30 5 5 5", "0 1.1 0 5 0 0 10 20 30 5 5"),
            "expected 12 values on a motion line, found 11",
            29,
        ),
        ("frames_more", t.replace("Frames: 2", "Frames: 1000000"), "but 2 motion lines", None),
        ("frames_less", t.replace("Frames: 2", "Frames: 1"), "but 2 motion lines", None),
        ("zero_frames", t.replace("Frames: 2", "Frames: 0"), "0 frames", 26),
        ("bad_frames", t.replace("Frames: 2", "Frames: two"), "bad frame count", 26),
        ("no_frame_time", t.replace("Frame Time: 0.0333333\n", ""), "expected 'Frame Time", 27),
        ("neg_frame_time", t.replace("0.0333333", "-1"), "positive", 27),
        (
            "nan_value",
            t.replace("0 1.1 0 5", "0 nan 0 5"),
            "non-finite value nan for Hips Yposition",
            29,
        ),
        (
            "inf_value",
            t.replace("10 20 30 5 5 5\n0", "10 20 inf 5 5 5\n0"),
            "non-finite value inf for Spine Yrotation",
            28,
        ),
        ("bad_value", t.replace("0 1.1 0 5", "0 1.1 0 5e"), "bad number '5e'", 29),
        ("dup_joint", t.replace("JOINT Leg", "JOINT Spine"), "duplicate joint name 'Spine'", 15),
        (
            "two_roots",
            t.replace("}\nMOTION", "}\nROOT B\n{\nOFFSET 0 0 0\n}\nMOTION"),
            "several ROOT",
            25,
        ),
        (
            "joint_in_end_site",
            t.replace("      OFFSET 0 0.5 0", "      JOINT X"),
            "inside an End Site",
            12,
        ),
        ("missing_offset", t.replace("    OFFSET 0.2 -1 0\n", ""), "has no OFFSET", None),
        ("garbage_line", t.replace("  JOINT Leg", "  BONE Leg"), "unexpected 'BONE Leg'", 15),
        (
            "no_brace",
            t.replace("JOINT Leg\n  {", "JOINT Leg\n  OFFSET 1 1 1\n  {"),
            "expected '{' after joint 'Leg'",
            16,
        ),
    ]


CASES = _bad_cases(__import__("tests.conftest", fromlist=["SMALL_BVH"]).SMALL_BVH)


@pytest.mark.parametrize(
    ("text", "message", "line"), [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_malformed_text_raises_one_clear_error(tmp_path, text, message, line):
    path = tmp_path / "bad.bvh"
    path.write_text(text)
    with pytest.raises(BVHError) as info:
        load_bvh(path)
    err = info.value
    assert str(path) in str(err) and message in str(err), str(err)
    if line is not None:
        assert err.line == line, str(err)
    assert "\n" not in str(err)


@pytest.mark.parametrize(
    ("payload", "message"),
    [
        (b"\x00\x01\x02garbage\xff" * 10, "NUL bytes"),
        (b"HIERARCHY\nROOT caf\xe9\n", "not UTF-8"),
        (bytes(range(1, 256)) * 4, "not UTF-8"),
    ],
    ids=["binary", "latin1", "bytes"],
)
def test_binary_input_raises(tmp_path, payload, message):
    path = tmp_path / "bin.bvh"
    path.write_bytes(payload)
    with pytest.raises(BVHError, match=message):
        load_bvh(path)


def test_directory_and_missing_file(tmp_path):
    (tmp_path / "dir.bvh").mkdir()
    with pytest.raises(BVHError, match="is a directory"):
        load_bvh(tmp_path / "dir.bvh")
    with pytest.raises(BVHError, match="cannot be read"):
        load_bvh(tmp_path / "missing.bvh")


# --- property: anything we can write reads back equal -----------------------------------------
@st.composite
def motions(draw):
    n = draw(st.integers(1, 8))
    parents, path = [-1], [0]  # depth-first order, the only order a BVH file can express
    for j in range(1, n):
        path = path[: draw(st.integers(1, len(path)))]
        parents.append(path[-1])
        path.append(j)
    f = draw(st.integers(1, 5))
    orders = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]
    channels = []
    for j in range(n):
        order = draw(st.sampled_from(orders))
        rot = tuple(f"{a}rotation" for a in order)
        pos = ("Xposition", "Yposition", "Zposition") if j == 0 or draw(st.booleans()) else ()
        channels.append(pos + rot)
    floats = st.floats(-50, 50, allow_nan=False, width=32)
    offsets = np.array(draw(st.lists(st.tuples(floats, floats, floats), min_size=n, max_size=n)))
    rng = np.random.default_rng(draw(st.integers(0, 2**31)))
    rotations = Rotation.random(f * n, random_state=rng).as_matrix().reshape(f, n, 3, 3)
    translations = np.repeat(offsets[None], f, axis=0)
    for j, ch in enumerate(channels):
        if ch[0] == "Xposition":
            translations[:, j] = rng.normal(scale=10, size=(f, 3))
    names = [f"j{j}:{draw(st.sampled_from(['a', 'B_1', 'Left-x']))}" for j in range(n)]
    return Motion(names, parents, offsets, channels, rotations, translations, 1 / 30)


@settings(max_examples=60, deadline=None)
@given(motions())
def test_any_written_motion_reads_back_equal(m):
    again = parse_bvh(format_bvh(m))
    assert again.names == m.names
    np.testing.assert_array_equal(again.parents, m.parents)
    np.testing.assert_allclose(again.offsets, m.offsets, atol=1e-6)
    np.testing.assert_allclose(again.rotations, m.rotations, atol=1e-6)
    np.testing.assert_allclose(again.translations, m.translations, atol=1e-6)
