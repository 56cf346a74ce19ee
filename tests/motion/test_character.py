"""The one processed character record: made from a rest clip, grown by preprocessing, kept by
the cache and by checkpoints (issue 28)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from nmb_lightning.data.cache import open_cache, read_character, write_character
from nmb_lightning.data.preprocess import NoUsableClip, prepare_character
from nmb_lightning.motion import Character, read_clip
from nmb_lightning.motion.skeleton import Skeleton

ARRAYS = (
    "parents", "offsets", "global_rotations", "facing", "raw_offsets", "rest_features", "mean",
    "std", "relations", "distances",
)  # fmt: skip
FIELDS = ("name", "names", "scale", "ground", "face_joints", "foot_joints", "yaw_deg", "group")


def _raw(zoo_cache: Path) -> Path:
    return Path(json.loads((zoo_cache / "manifest.json").read_text())["raw_dir"])


def test_a_prepared_character_is_what_the_cache_gives_back(zoo_cache, tmp_path):
    raw = _raw(zoo_cache)
    files = sorted((raw / "Wolf").glob("*.bvh"))
    tables = (str(raw / "face_joints.tsv"),)
    character, clips, skipped = prepare_character("Wolf", files, raw, face_tables=tables)
    assert not skipped and clips and character.source == "Wolf/Wolf_TPOSE.bvh"
    assert character.mean.shape == character.std.shape == (character.n_joints, 13)
    write_character(tmp_path, character, [c.record for c in clips], "h")
    back, records, digest = read_character(tmp_path, "Wolf")
    assert digest == "h" and [r.stem for r in records] == [c.record.stem for c in clips]
    for f in FIELDS:
        assert getattr(back, f) == getattr(character, f), f
    for f in ARRAYS:
        np.testing.assert_array_equal(getattr(back, f), getattr(character, f), err_msg=f)
    assert back.kinematic_chains == character.kinematic_chains
    # the cache's character canonicalises a raw clip exactly as the freshly made one does
    run = read_clip(raw / "Wolf" / "__Run.bvh")
    np.testing.assert_array_equal(back.features(run), character.features(run))
    # and the zoo's cache (made by preprocess) holds the same character, embeddings added
    cached = open_cache(zoo_cache).characters["Wolf"]
    np.testing.assert_array_equal(cached.mean, character.mean)
    assert cached.embeddings.shape[0] == cached.n_joints and character.embeddings is None


def test_the_checkpoint_keeps_topology_and_statistics_only(zoo_cache, tmp_path):
    wolf = open_cache(zoo_cache).characters["Wolf"]
    torch.save(wolf.to_checkpoint(), tmp_path / "c.pt")
    back = Character.from_checkpoint("Wolf", torch.load(tmp_path / "c.pt", weights_only=True))
    assert back.same_topology(wolf) and back.matches(list(wolf.names), wolf.parents.tolist())
    np.testing.assert_array_equal(back.std, wolf.std)
    np.testing.assert_array_equal(back.relations, wolf.relations)  # derived from the topology
    with pytest.raises(ValueError, match="no rest pose to canonicalise against"):
        back.features(read_clip(_raw(zoo_cache) / "Wolf" / "__Run.bvh"))


def test_topology_conditions_derive_unless_given():
    parents = np.array([-1, 0, 1, 0])
    c = Character("c", ("a", "b", "c", "d"), parents)
    skel = Skeleton(c.names, parents, np.zeros((4, 3)))
    np.testing.assert_array_equal(c.relations, skel.relations())
    assert c.relations.dtype == np.int8 and c.kinematic_chains == skel.kinematic_chains()
    given = np.zeros((4, 4), np.int8)
    assert c.replace(relations=given).relations is given  # an AnyTop import keeps AnyTop's
    other = Character("o", ("a", "b", "c", "d"), np.array([-1, 0, 0, 0]))
    assert not c.same_topology(other) and c.same_topology(c.replace(name="x"))
    with pytest.raises(ValueError, match="4 joint names"):
        Character("bad", ("a", "b", "c", "d"), np.array([-1, 0]))


def test_a_folder_without_a_usable_clip_says_why_per_file(tmp_path):
    bad = tmp_path / "Thing"
    bad.mkdir()
    (bad / "a.bvh").write_text("HIERARCHY\nnonsense\n")
    with pytest.raises(NoUsableClip, match="no readable BVH file") as info:
        prepare_character("Thing", [bad / "a.bvh"], tmp_path)
    assert [p for p, _ in info.value.skipped] == ["Thing/a.bvh"]
