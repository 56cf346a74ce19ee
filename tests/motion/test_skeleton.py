"""Skeleton conditions (R_S, D_S, chains), foot and face joints."""

from __future__ import annotations

import numpy as np
import pytest

from nmb_lightning.motion import FaceJointsError, Skeleton, read_clip, resolve_face_joints
from nmb_lightning.motion.characters import joint_side, truebones_characters
from nmb_lightning.motion.skeleton import (
    REL_CHILD,
    REL_END_EFFECTOR,
    REL_NONE,
    REL_PARENT,
    REL_SELF,
    REL_SIBLING,
)

from ..conftest import requires_shared

#      0 root
#     / \
#    1   4
#   / \    \
#  2   3    5 - 6 - 7 - 8 - 9 - 10
PARENTS = [-1, 0, 1, 1, 0, 4, 5, 6, 7, 8, 9]
NAMES = ["Hips", "Spine", "L_Foot", "R_Toe", "Tail", "T1", "T2", "T3", "T4", "T5", "T6"]


@pytest.fixture
def skel() -> Skeleton:
    return Skeleton(NAMES, np.array(PARENTS), np.ones((len(NAMES), 3)))


def test_relations(skel):
    rel = skel.relations()
    assert rel[0, 0] == REL_SELF and rel[2, 2] == rel[10, 10] == REL_END_EFFECTOR
    assert rel[1, 0] == REL_PARENT and rel[0, 1] == REL_CHILD
    assert rel[2, 3] == REL_SIBLING and rel[1, 4] == REL_SIBLING
    assert rel[0, 2] == REL_NONE and rel[2, 5] == REL_NONE
    assert rel[0, 4] == REL_CHILD and rel[0, 0] != REL_SIBLING  # the root has no siblings


def test_distances_clip_at_five(skel):
    d = skel.distances()
    assert d.shape == (11, 11) and (d == d.T).all() and (np.diag(d) == 0).all()
    assert d[2, 3] == 2 and d[2, 4] == 3 and d[0, 6] == 3 and d[0, 10] == 5 and d[2, 10] == 5
    assert d.max() == 5


def test_kinematic_chains(skel):
    assert skel.kinematic_chains("h_first") == [[0, 4, 5, 6, 7, 8, 9, 10], [0, 1, 3], [1, 2]]
    assert skel.kinematic_chains("l_first") == [[0, 1, 2], [1, 3], [0, 4, 5, 6, 7, 8, 9, 10]]
    with pytest.raises(ValueError, match="policy"):
        skel.kinematic_chains("middle")


def test_foot_joints_include_descendants(skel):
    assert skel.foot_joints() == [2, 3]
    named = Skeleton(["root", "BN_Hoof", "tip"], np.array([-1, 0, 1]), np.ones((3, 3)))
    assert named.foot_joints() == [1, 2]
    assert named.foot_joints(all_joints=True) == [0, 1, 2]


def test_rejects_bad_trees():
    with pytest.raises(ValueError, match="before its child"):
        Skeleton(["a", "b", "c"], np.array([-1, 2, 0]), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="one root"):
        Skeleton(["a", "b"], np.array([-1, -1]), np.zeros((2, 3)))


def test_joint_side_markers():
    assert joint_side("Bip01_R_Thigh") == "R" and joint_side("LeftUpLeg") == "L"
    assert joint_side("RHipJoint") == "R" and joint_side("UpperLeg_L") == "L"
    assert joint_side("mixamorig:RightShoulder") == "R" and joint_side("Spine") is None


def test_character_table_has_the_zoo():
    table = truebones_characters()
    assert len(table) == 70
    groups = {c.group for c in table.values()}
    assert groups == {"quadrupeds", "bipeds", "millipeds", "snakes", "fish", "flying"}
    assert table["Anaconda"].yaw_deg == -90 and not table["Dragon"].grounded


@requires_shared
@pytest.mark.parametrize(
    ("rel", "character", "expected"),
    [
        (
            "truebones/Scorpion/Scorpion___SlowForward_839.bvh",
            "Scorpion",
            ["Bip01_R_Thigh_4", "Bip01_L_Thigh1_4", "Bip01_R_Forearm", "Bip01_L_Forearm"],
        ),
        (
            "truebones/Chicken/Chicken_Walk.bvh",
            "Chicken",
            ["Bip01_R_Thigh", "Bip01_L_Thigh", "BN_Finger_R_01", "BN_Finger_L_01"],
        ),
        # GANimator's elephant is not the Zoo rig: AnyTop's indices point at the wrong side and
        # are rejected; the name heuristic takes over.
        (
            "truebones/Elephant/idle1.bvh",
            "Elephant",
            ["Bip01_R_Thigh", "Bip01_L_Thigh", "Bip01_R_UpperArm", "Bip01_L_UpperArm"],
        ),
        ("humanoid/01_01.bvh", None, ["RightUpLeg", "LeftUpLeg", "RightShoulder", "LeftShoulder"]),
        (
            "humanoid/dataset-1_walk_normal_002.bvh",
            None,
            ["UpperLeg_R", "UpperLeg_L", "UpperArm_R", "UpperArm_L"],
        ),
        (
            "humanoid/test_freebvh.bvh",
            None,
            [
                "mixamorig:RightUpLeg",
                "mixamorig:LeftUpLeg",
                "mixamorig:RightShoulder",
                "mixamorig:LeftShoulder",
            ],
        ),
    ],
)
def test_face_joint_resolution(shared_data, rel, character, expected):
    skel = read_clip(shared_data / rel).skeleton
    got = resolve_face_joints(skel, character)
    assert [skel.names[j] for j in got] == expected


def test_face_joints_explicit_table_and_error(tmp_path, monkeypatch, skel):
    with pytest.raises(FaceJointsError, match="name the right hip"):
        resolve_face_joints(skel, "Blob")
    assert resolve_face_joints(skel, names=["R_Toe", "L_Foot", "T1", "Spine"]) == [3, 2, 5, 1]
    with pytest.raises(FaceJointsError, match="'Nope'"):
        resolve_face_joints(skel, names=["R_Toe", "L_Foot", "T1", "Nope"])
    table = tmp_path / "faces.tsv"
    table.write_text(
        "character\tr_hip\tl_hip\tr_shoulder\tl_shoulder\nBlob\tR_Toe\tL_Foot\tT2\tT1\n"
    )
    monkeypatch.setenv("NMB_FACE_JOINTS", str(table))
    assert resolve_face_joints(skel, "Blob") == [3, 2, 6, 5]


def test_same_topology_is_names_in_order_and_parents():
    from nmb_lightning.motion.skeleton import same_topology

    names, parents = ["root", "spine", "head"], np.array([-1, 0, 1])
    assert same_topology(names, parents, tuple(names), [-1, 0, 1])  # lists, tuples, arrays
    assert not same_topology(names, parents, ["root", "head", "spine"], parents)  # order
    assert not same_topology(names, parents, names, [-1, 0, 0])  # another parent
    assert not same_topology(names, parents, names[:2], parents[:2])  # fewer joints
