"""Write the bad-input corpus next to this script (deterministic; never hand-edit the files).

``python tests/data/bad/make_corpus.py`` regenerates it; tests/data/test_bad_inputs.py checks
the committed files equal this script's output, then feeds each one to every entry point.
Each entry of ``CASES`` is (file name, bytes, expectation): ``"bvh"`` means the reader must
refuse it with a BVHError, ``"later"`` means the file is a valid BVH that a later stage must
refuse (too few frames, too many joints, absurd values).
"""

from __future__ import annotations

import random
from pathlib import Path

HERE = Path(__file__).resolve().parent

GOOD = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 1 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
\tJOINT Spine
\t{
\t\tOFFSET 0 0.3 0
\t\tCHANNELS 3 Zrotation Yrotation Xrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 0.3 0
\t\t}
\t}
\tJOINT LeftLeg
\t{
\t\tOFFSET 0.2 -0.1 0
\t\tCHANNELS 3 Zrotation Yrotation Xrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 -0.8 0
\t\t}
\t}
}
MOTION
Frames: {frames}
Frame Time: 0.0333333
"""


def _motion_lines(n: int, value: str | None = None) -> str:
    rows = []
    for f in range(n):
        vals = [f * 0.01, 1.0, 0.0, f * 1.0, 0.0, 0.0, 5.0, 0.0, 0.0, -5.0, 0.0, 0.0]
        rows.append(" ".join(value if (value and k == 4) else f"{v:g}" for k, v in enumerate(vals)))
    return "\n".join(rows) + "\n"


def good(frames: int = 40) -> str:
    return GOOD.replace("{frames}", str(frames)) + _motion_lines(frames)


def _chain(n_joints: int, frames: int = 40) -> str:
    lines = [
        "HIERARCHY",
        "ROOT J0",
        "{",
        "OFFSET 0 1 0",
        "CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation",
    ]
    for j in range(1, n_joints):
        lines += [f"JOINT J{j}", "{", "OFFSET 0 0.1 0", "CHANNELS 3 Zrotation Yrotation Xrotation"]
    lines += ["End Site", "{", "OFFSET 0 0.1 0", "}"] + ["}"] * n_joints
    n_chan = 6 + 3 * (n_joints - 1)
    lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.0333333"]
    lines += [" ".join(["0"] * n_chan) for _ in range(frames)]
    return "\n".join(lines) + "\n"


def cases() -> list[tuple[str, bytes, str]]:
    g = good()
    head, motion = g.split("MOTION\n")
    rng = random.Random(7)
    out: list[tuple[str, str | bytes, str]] = [
        ("empty.bvh", "", "bvh"),
        ("garbage.bvh", bytes(rng.randrange(256) for _ in range(2048)), "bvh"),
        (
            "not_utf8_name.bvh",
            g.replace("Spine", "Sp\udcffine").encode("utf-8", "surrogateescape"),
            "bvh",
        ),
        ("truncated_after_hierarchy.bvh", "HIERARCHY\n", "bvh"),
        ("truncated_in_root.bvh", g[: g.index("JOINT Spine")], "bvh"),
        ("truncated_before_motion.bvh", head, "bvh"),
        ("truncated_after_frames.bvh", head + "MOTION\nFrames: 40\n", "bvh"),
        ("truncated_mid_line.bvh", g[: len(g) - 200], "bvh"),
        (
            "wrong_value_count.bvh",
            g.replace(
                _motion_lines(40).splitlines()[3], _motion_lines(40).splitlines()[3] + " 1 2"
            ),
            "bvh",
        ),
        ("nan_values.bvh", GOOD.replace("{frames}", "40") + _motion_lines(40, "nan"), "bvh"),
        ("inf_values.bvh", GOOD.replace("{frames}", "40") + _motion_lines(40, "inf"), "bvh"),
        ("bad_number.bvh", g.replace("OFFSET 0.2 -0.1 0", "OFFSET 0.2 -0.1 zero"), "bvh"),
        ("frames_declared_1e6.bvh", g.replace("Frames: 40", "Frames: 1000000"), "bvh"),
        ("zero_frames.bvh", GOOD.replace("{frames}", "0"), "bvh"),
        ("duplicate_joint_names.bvh", g.replace("JOINT LeftLeg", "JOINT Spine"), "bvh"),
        ("empty_joint_name.bvh", g.replace("JOINT LeftLeg", "JOINT"), "bvh"),
        ("extra_closing_brace.bvh", g.replace("MOTION", "}\nMOTION"), "bvh"),
        ("missing_closing_brace.bvh", g.replace("}\nMOTION", "MOTION", 1), "bvh"),
        (
            "unknown_channel.bvh",
            g.replace(
                "CHANNELS 3 Zrotation Yrotation Xrotation",
                "CHANNELS 3 Zrotation Yrotation Wrotation",
                1,
            ),
            "bvh",
        ),
        (
            "channel_count_mismatch.bvh",
            g.replace("CHANNELS 3 Zrotation", "CHANNELS 4 Zrotation", 1),
            "bvh",
        ),
        ("no_motion_section.bvh", head.rstrip() + "\n", "bvh"),
        ("one_frame.bvh", good(1), "later"),
        ("absurd_offsets.bvh", g.replace("OFFSET 0 0.3 0", "OFFSET 0 1e30 0"), "later"),
        ("one_joint.bvh", _chain(1), "later"),
        ("joints_200.bvh", _chain(200), "later"),
        ("shorter_than_overlap.bvh", good(8), "later"),
    ]
    return [(n, d.encode() if isinstance(d, str) else d, e) for n, d, e in out]


def main() -> None:
    for name, data, _ in cases():
        (HERE / name).write_bytes(data)
    (HERE / "directory.bvh").mkdir(exist_ok=True)
    (HERE / "directory.bvh" / ".keep").write_text("a directory named like a BVH file\n")


if __name__ == "__main__":
    main()
