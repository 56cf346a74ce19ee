"""The procedural creature zoo: layout, determinism, loadability, facing, contacts, ground truth."""

from __future__ import annotations

import csv
import dataclasses
import json
import time
from pathlib import Path

import numpy as np
import pytest

from nmb_lightning.commands.zoo import main
from nmb_lightning.motion import (
    Character,
    facing_rotations,
    load_bvh,
    read_clip,
    resolve_face_joints,
    save_bvh,
)
from nmb_lightning.zoo.generate import (
    DEFAULT_CHARACTERS,
    MOTIONS,
    CharacterSpec,
    generate_zoo,
    render,
    render_blend,
)

GROUPS = {"bipeds", "quadrupeds", "millipeds", "snakes", "flying"}
LEGGED = [c.name for c in DEFAULT_CHARACTERS if c.plan != "snake"]
SNAKES = [c.name for c in DEFAULT_CHARACTERS if c.plan == "snake"]


@pytest.fixture(scope="module")
def zoo(tmp_path_factory) -> tuple[Path, dict, float]:
    out = tmp_path_factory.mktemp("zoo")
    t0 = time.perf_counter()
    index = generate_zoo(out, seed=0)
    return out, index, time.perf_counter() - t0


@pytest.fixture(scope="module")
def faces(zoo) -> dict[str, list[str]]:
    with open(zoo[0] / "face_joints.tsv", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh, delimiter="\t"))
    return {
        r["character"]: [r["r_hip"], r["l_hip"], r["r_shoulder"], r["l_shoulder"]] for r in rows
    }


@pytest.fixture(scope="module")
def characters(zoo, faces) -> dict[str, Character]:
    out = zoo[0]
    return {
        name: Character.from_rest_file(out / name / f"{name}_TPOSE.bvh", name, face)
        for name, face in faces.items()
    }


def _files(root: Path) -> list[Path]:
    return sorted(p.relative_to(root) for p in root.rglob("*") if p.is_file())


def _clips(out: Path) -> list[Path]:
    return sorted(p for p in out.glob("*/__*.bvh"))


# --- layout and determinism ---------------------------------------------------------------------
def test_same_seed_gives_identical_bytes(zoo, tmp_path):
    out = zoo[0]
    again = tmp_path / "again"
    assert generate_zoo(again, seed=0) == zoo[1]
    assert _files(again) == _files(out)
    for rel in _files(out):
        assert (again / rel).read_bytes() == (out / rel).read_bytes(), rel


def test_other_seed_gives_other_motions(zoo, tmp_path):
    other = tmp_path / "other"
    generate_zoo(other, seed=1)
    for clip in _clips(zoo[0]):
        assert (other / clip.relative_to(zoo[0])).read_bytes() != clip.read_bytes(), clip


def test_truebones_layout(zoo):
    out = zoo[0]
    lines = (out / "characters.tsv").read_text("utf-8").splitlines()
    assert lines[0] == "character\tgroup"
    groups = dict(ln.split("\t") for ln in lines[1:])
    assert len(groups) >= 12 and set(groups.values()) == GROUPS
    assert set(MOTIONS) >= {"Walk", "Run", "Idle", "Attack", "Turn"}
    lengths = []
    for name in groups:
        names = {p.name for p in (out / name).glob("*.bvh")}
        assert names == {f"{name}_TPOSE.bvh"} | {f"__{m}.bvh" for m in MOTIONS}
        for m in MOTIONS:
            text = (out / name / f"__{m}.bvh").read_text("utf-8")
            assert "\nFrame Time: 0.0333333\n" in text
            lengths.append(int(text.split("\nFrames: ")[1].split("\n")[0]))
    assert 60 <= min(lengths) and max(lengths) <= 320 and sum(n > 240 for n in lengths) >= 5
    zoo_json = json.loads((out / "zoo.json").read_text("utf-8"))
    assert zoo_json["seed"] == 0 and zoo_json["version"] >= 1
    assert {c["name"]: c["group"] for c in zoo_json["characters"]} == groups


def test_joint_counts_span_tiny_to_large(zoo):
    out = zoo[0]
    counts = {
        c["name"]: c["joints"] for c in json.loads((out / "zoo.json").read_text())["characters"]
    }
    for name, n in counts.items():
        assert load_bvh(out / name / f"{name}_TPOSE.bvh").n_joints == n
    assert min(counts.values()) <= 10 and max(counts.values()) >= 55


def test_every_bvh_round_trips(zoo, tmp_path):
    files = sorted(zoo[0].rglob("*.bvh"))
    assert len(files) >= 12 * 6 + len(zoo[1]["entries"])
    for f in files:
        motion = load_bvh(f)
        save_bvh(motion, tmp_path / "copy.bvh")
        again = load_bvh(tmp_path / "copy.bvh")
        assert again.names == motion.names and again.channels == motion.channels, f
        np.testing.assert_allclose(again.rotations, motion.rotations, atol=1e-6, err_msg=str(f))
        scale = np.abs(motion.offsets).max()
        np.testing.assert_allclose(again.translations, motion.translations, atol=1e-6 * scale)


# --- skeleton roles -----------------------------------------------------------------------------
def test_face_joints_resolve_from_the_table(zoo, faces):
    out = zoo[0]
    assert set(faces) == {c.name for c in DEFAULT_CHARACTERS}
    for name, face in faces.items():
        skel = read_clip(out / name / f"{name}_TPOSE.bvh").skeleton
        idx = resolve_face_joints(skel, name, tables=(str(out / "face_joints.tsv"),))
        assert [skel.names[j] for j in idx] == face


def test_name_heuristic_finds_hips_and_shoulders_where_named(zoo, faces):
    named = [
        c.name
        for c in DEFAULT_CHARACTERS
        if c.arms in ("human", "small", "claws") or c.plan == "quadruped"
    ]
    assert len(named) >= 6
    for name in named:
        skel = read_clip(zoo[0] / name / f"{name}_TPOSE.bvh").skeleton
        sides = [skel.names[j] for j in resolve_face_joints(skel, f"unlisted-{name}")]
        assert sides[2:] == faces[name][2:]
        assert sides[0].startswith("Bip01_R_") and sides[1].startswith("Bip01_L_")


def test_raw_files_face_different_ways_and_canonical_clips_face_z(zoo, characters):
    out, raw_facings = zoo[0], set()
    for name, character in characters.items():
        face = list(character.face_joints)
        tpose = read_clip(out / name / f"{name}_TPOSE.bvh")
        yaw = facing_rotations(tpose.global_positions()[0], face)
        raw_facings.add(round(float(np.degrees(np.arctan2(yaw[0, 2], yaw[0, 0])))))
        for m in MOTIONS:
            pos = character.canonical(read_clip(out / name / f"__{m}.bvh")).global_positions()
            r = facing_rotations(pos[0], face)
            assert abs(np.degrees(np.arctan2(r[0, 2], r[0, 0]))) < 1.0, (name, m)
            assert pos[..., 1].min() > -0.01, (name, m)  # nothing sinks into the ground
    assert len(raw_facings) >= 5


# --- motion quality -----------------------------------------------------------------------------
@pytest.mark.parametrize("name", LEGGED)
def test_walks_go_forward_on_planted_feet(zoo, characters, name):
    character = characters[name]
    clip = read_clip(zoo[0] / name / "__Walk.bvh")
    pos = character.canonical(clip).global_positions()
    travel = pos[-1, 0] - pos[0, 0]
    assert travel[2] > 2.0 * abs(travel[0]) and travel[2] > 0.5  # canonical units (~metres)

    feet = list(character.foot_joints)
    assert feet, "foot joints by name"
    contact = character.features(clip)[:, feet, 12] > 0
    assert contact.mean() > 0.4
    step = np.linalg.norm(pos[1:, feet] - pos[:-1, feet], axis=-1)
    assert np.median(step[contact]) < 1e-6  # contact feet are mostly exactly planted
    assert np.mean(step < 1e-6) > 0.3  # stances last (walk duty 0.62)
    assert abs(pos[:, feet, 1].min()) < 0.01  # and on the ground


@pytest.mark.parametrize("name", SNAKES)
@pytest.mark.parametrize("motion", ["Walk", "Run"])
def test_snakes_travel_forward_on_the_ground(zoo, characters, name, motion):
    pos = (
        characters[name].canonical(read_clip(zoo[0] / name / f"__{motion}.bvh")).global_positions()
    )
    travel = pos[-1, 0] - pos[0, 0]
    length = np.linalg.norm(np.diff(pos[0], axis=0), axis=-1).sum()
    assert travel[2] > 0.8 * np.linalg.norm(travel[[0, 2]]) and travel[2] > 0.3 * length
    assert np.ptp(pos[..., 1]) < 0.05  # the body stays on the ground


def test_idle_and_attack_stay_in_place(zoo, characters):
    for name, character in characters.items():
        for m in ("Idle", "Attack"):
            pos = character.canonical(read_clip(zoo[0] / name / f"__{m}.bvh")).global_positions()
            assert np.linalg.norm(pos[-1, 0, [0, 2]] - pos[0, 0, [0, 2]]) < 0.15, (name, m)


def test_rendering_scales_with_the_character():
    spec = DEFAULT_CHARACTERS[0]
    big = dataclasses.replace(spec, size=2.5 * spec.size)
    a, b = render(spec, "Run", 50), render(big, "Run", 50)
    assert a.n_frames == 50 and a.frame_time == pytest.approx(1 / 30, rel=1e-5)
    np.testing.assert_allclose(b.global_positions(), 2.5 * a.global_positions(), atol=1e-9)


def test_render_accepts_any_spec():
    spec = CharacterSpec("Tiny", "bipeds", "biped", 5.0, feet="tiny", spine=1, neck=0)
    motion = render(spec, "Walk", 30)
    assert motion.n_joints == 10 and motion.rotations.shape == (30, 10, 3, 3)


# --- ground truth -------------------------------------------------------------------------------
def test_ground_truth_index(zoo):
    out, index = zoo[0], zoo[1]
    assert json.loads((out / "ground_truth" / "index.json").read_text()) == index
    kinds = {e["kind"] for e in index["entries"]}
    assert kinds == {"retarget", "blend"}
    for e in index["entries"]:
        gt = load_bvh(out / e["gt"])
        assert gt.n_frames == e["frames"], e["gt"]
        if e["kind"] == "retarget":
            src = load_bvh(out / e["src_clip"])
            tgt = e["tgt_character"]
            rest = load_bvh(out / tgt / f"{tgt}_TPOSE.bvh")
            assert e["src_clip"].startswith(e["src_character"] + "/")
            assert gt.n_frames == src.n_frames and gt.names == rest.names
            continue
        z = e["zones"]
        ref, tgt = load_bvh(out / e["ref_clip"]), load_bvh(out / e["tgt_clip"])
        assert e["overlap"] == 30 and z["ref_s"] == 0 and z["ref_e"] == ref.n_frames
        assert z["overlap_s"] == z["tgt_s"] == ref.n_frames - e["overlap"]
        assert z["overlap_e"] == ref.n_frames
        assert z["tgt_e"] == gt.n_frames == ref.n_frames + tgt.n_frames - e["overlap"]


def test_blend_starts_as_its_ref_and_ends_as_its_tgt(zoo):
    out = zoo[0]
    for e in (e for e in zoo[1]["entries"] if e["kind"] == "blend"):
        gt, ref = load_bvh(out / e["gt"]), load_bvh(out / e["ref_clip"])
        s = e["zones"]["overlap_s"]
        np.testing.assert_allclose(gt.rotations[:s], ref.rotations[:s], atol=1e-6)
        np.testing.assert_allclose(
            gt.translations[:s], ref.translations[:s], atol=1e-6 * np.abs(ref.offsets).max()
        )
        tgt = load_bvh(out / e["tgt_clip"])
        speed = [
            np.linalg.norm(np.diff(m.root_translation[-30:, [0, 2]], axis=0), axis=-1).mean()
            for m in (gt, tgt)
        ]
        assert speed[0] == pytest.approx(speed[1], rel=0.15, abs=0.002 * np.abs(ref.offsets).max())


def test_blend_is_continuous_through_the_window():
    ref, tgt = "Walk", "Run"
    motion = render_blend("Wolf", ref, tgt, 90, 90)
    pos = motion.global_positions()
    size = np.ptp(pos[0], axis=0).max()
    accel = np.linalg.norm(np.diff(pos, 2, axis=0), axis=-1).max(axis=1) / size
    window = accel[55:95]
    assert window.max() < 3.0 * np.percentile(accel[95:], 99)


def test_command_line_prints_a_summary(tmp_path, capsys):
    assert main([str(tmp_path / "z"), "--seed", "3", "--frames-scale", "0.2"]) == 0
    line = capsys.readouterr().out.strip()
    assert "\n" not in line and "characters" in line and "ground-truth" in line
    assert (tmp_path / "z" / "ground_truth" / "index.json").exists()


def _twist_flips(motion) -> int:
    """Joint-frames whose local rotation jumps by > 90° while its children's bone directions
    turn by at least 60° less: rotation jumps the positions do not explain."""
    r, pos = motion.rotations, motion.global_positions()
    step = np.swapaxes(r[:-1], -1, -2) @ r[1:]
    jump = np.degrees(np.arccos(np.clip((np.trace(step, axis1=-2, axis2=-1) - 1) / 2, -1, 1)))
    count = 0
    for j in range(motion.n_joints):
        kids = [c for c in range(motion.n_joints) if motion.parents[c] == j]
        if not kids:
            continue
        d = pos[:, kids] - pos[:, j : j + 1]
        d /= np.linalg.norm(d, axis=-1, keepdims=True) + 1e-12
        turn = np.degrees(np.arccos(np.clip((d[1:] * d[:-1]).sum(-1), -1, 1))).max(-1)
        count += int(((jump[:, j] > 90) & (jump[:, j] > turn + 60)).sum())
    return count


def test_local_rotations_are_continuous_in_every_zoo_file(zoo):
    """The leg IK's frames used to flip by 180° about the bone where positions move smoothly
    (generator v1: 220 joint-frames in Gecko Run, Beetle Run and Pony→Beetle Run)."""
    flips = {
        p.relative_to(zoo[0]).as_posix(): n
        for p in sorted(zoo[0].rglob("*.bvh"))
        if (n := _twist_flips(load_bvh(p)))
    }
    assert flips == {}


def test_branch_continuity_keeps_every_position():
    from nmb_lightning.motion.kinematics import forward_kinematics
    from nmb_lightning.zoo.render import continuous_branches

    rng = np.random.default_rng(0)
    parents = np.array([-1, 0, 1, 2])
    offsets = np.array([[0, 0, 0], [0, 1.0, 0], [0, 1.0, 0], [0, 0.5, 0.0]])
    n = 20
    axis = np.array([0, 1.0, 0])
    flip = 2 * np.outer(axis, axis) - np.eye(3)
    local = np.broadcast_to(np.eye(3), (n, 4, 3, 3)).copy()
    bend = np.linspace(0, 1, n)
    local[:, 2] = [[[1, 0, 0], [0, np.cos(b), -np.sin(b)], [0, np.sin(b), np.cos(b)]] for b in bend]
    flipped = local.copy()
    mask = rng.random(n) < 0.4
    flipped[mask, 1] = flipped[mask, 1] @ flip  # joint 1 turns by π about its bone ...
    flipped[mask, 2] = flip @ flipped[mask, 2]  # ... and its child compensates
    trans = np.repeat(offsets[None], n, 0)
    pos = forward_kinematics(flipped, trans, parents)[1]
    fixed = continuous_branches(flipped, parents, offsets)
    np.testing.assert_allclose(forward_kinematics(fixed, trans, parents)[1], pos, atol=1e-12)
    if not mask[0]:  # the first frame sets the branch: then every flip is undone
        np.testing.assert_allclose(fixed, local, atol=1e-12)
    step = np.swapaxes(fixed[:-1, 1], -1, -2) @ fixed[1:, 1]
    assert np.trace(step, axis1=-2, axis2=-1).min() > 3 - 1e-9  # joint 1 no longer jumps
