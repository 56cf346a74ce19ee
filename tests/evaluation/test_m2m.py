"""Motion2Motion on the zoo: exact on its own examples, guided by the correspondence, the
target's skeleton and the source's length, deterministic, clear about missing legs."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from nmb_lightning.blending.subjects import character_data
from nmb_lightning.data.cache import open_cache
from nmb_lightning.data.stats import normalize
from nmb_lightning.evaluation.m2m import (
    CorrespondenceError,
    M2MConfig,
    coarse_ratio,
    derive_correspondence,
    legs,
    m2m,
    pyramid_lengths,
    read_correspondence,
    retarget,
)
from nmb_lightning.motion import load_bvh

from .. import cli
from ..conftest import REPO


@pytest.fixture(scope="module")
def cache(zoo_cache):
    return open_cache(zoo_cache)


def _clips(cache, name):
    d = character_data(cache, name)
    return {
        c.stem: normalize(cache.load_clip(name, c.stem).astype(np.float64), d.mean, d.std)
        for c in cache.clips[name]
    }


def test_pyramid_follows_the_longest_example_as_released():
    cfg = M2MConfig()
    assert pyramid_lengths(173, coarse_ratio([173], cfg), cfg.pyr_factor)[0] == 55
    # a 100-frame source with a 318-frame example: 8 levels from 17 frames
    lengths = pyramid_lengths(100, coarse_ratio([120, 318], cfg), cfg.pyr_factor)
    assert lengths == [17, 23, 31, 41, 55, 73, 97, 100]
    assert pyramid_lengths(5, 0.5, 0.75) == [2, 3, 4, 5]  # a step of less than a frame adds one


def test_legs_and_derived_correspondence(cache):
    wolf, goblin, viper = (cache.characters[n] for n in ("Wolf", "Goblin", "Viper"))
    assert set(legs(wolf)) == {"r_hip", "l_hip", "r_shoulder", "l_shoulder"}
    assert set(legs(goblin)) == {"r_hip", "l_hip"}  # a biped's arms end in no foot
    # a bird's thighs stand in for its missing shoulders: legs once, not twice or never
    assert set(legs(cache.characters["Chick"])) == {"r_hip", "l_hip"}
    assert legs(viper) == {}
    pairs = derive_correspondence(goblin, wolf)
    assert {t for t, _ in pairs} == set(legs(goblin)["r_hip"]) | set(legs(goblin)["l_hip"])
    assert derive_correspondence(goblin, wolf, root=True) == [(0, 0), *pairs]
    # each leg's first joint (the hip) maps onto the other's hip, its last onto the last foot
    for role in ("r_hip", "l_hip"):
        t, s = legs(goblin)[role], legs(wolf)[role]
        assert (t[0], s[0]) in pairs and (t[-1], s[-1]) in pairs
    with pytest.raises(CorrespondenceError, match="Wolf -> Viper: no leg correspondence"):
        derive_correspondence(viper, wolf)


def test_source_among_the_examples_is_reproduced(cache):
    """Every patch of the source is an example patch (distance 0, so its normalised distance
    is the minimum too): M2M must give the source back to rounding."""
    wolf = _clips(cache, "Wolf")
    src = wolf["Wolf___Walk_0"]
    pairs = derive_correspondence(cache.characters["Wolf"], cache.characters["Wolf"])
    out = m2m(src, list(wolf.values()), pairs, seed=0)
    assert out.shape == src.shape
    assert np.abs(out - src).max() < 1e-9


def test_corresponded_joints_follow_the_source(cache):
    wolf, pony = _clips(cache, "Wolf"), _clips(cache, "Pony")
    pairs = derive_correspondence(cache.characters["Pony"], cache.characters["Wolf"])
    tj, sj = [t for t, _ in pairs], [s for _, s in pairs]
    errs = {}
    for stem in ("Wolf___Walk_0", "Wolf___Run_0"):
        src = wolf[stem]
        out = m2m(src, list(pony.values()), pairs, seed=0)
        assert out.shape == (len(src), cache.characters["Pony"].n_joints, 13)
        errs[stem] = (out, src)
    (walk_out, walk), (_, run) = errs["Wolf___Walk_0"], errs["Wolf___Run_0"]
    n = min(len(walk), len(run))
    own = np.abs(walk_out[:n, tj] - walk[:n, sj]).mean()
    other = np.abs(walk_out[:n, tj] - run[:n, sj]).mean()
    assert own < 0.8 * other, (own, other)  # it follows its own source, not any motion
    again = m2m(walk, list(pony.values()), pairs, seed=0)
    np.testing.assert_array_equal(again, walk_out)  # deterministic under a seed


def _cli(cache_dir, target, out) -> subprocess.CompletedProcess:
    args = ["--cache", str(cache_dir), "--source", "Wolf/Wolf___Walk_0", "--target", target]
    return cli.run(
        [sys.executable, "-m", "nmb_lightning.commands.m2m", *args, "--out", str(out)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_retarget_and_cli_write_the_target_skeleton(cache, zoo_cache, tmp_path):
    feats, data, pairs = retarget(cache, "Wolf/Wolf___Walk_0", "Goblin")
    assert data.name == "Goblin" and feats.shape[1] == data.n_joints
    out = tmp_path / "m2m"
    res = _cli(zoo_cache, "Goblin", out)
    assert res.returncode == 0, res.stderr[-2000:]
    m = load_bvh(out / "m2m.bvh")
    assert tuple(m.names) == data.names and m.n_frames == len(feats)
    zones = json.loads((out / "m2m.zones.json").read_text())
    assert zones["method"] == "m2m" and len(zones["pairs"]) == len(pairs)
    bad = _cli(zoo_cache, "Viper", tmp_path / "x")
    assert bad.returncode == 2 and "no leg correspondence" in bad.stderr
    assert "Traceback" not in bad.stderr and not (tmp_path / "x").exists()


def test_manual_correspondence_file(cache, tmp_path):
    goblin, wolf = cache.characters["Goblin"], cache.characters["Wolf"]
    f = tmp_path / "pairs.json"
    f.write_text(json.dumps({"pairs": [[goblin.names[0], wolf.names[0]]]}))
    assert read_correspondence(f, goblin, wolf) == [(0, 0)]
    f.write_text(json.dumps({"pairs": [["NoSuchJoint", wolf.names[0]]]}))
    with pytest.raises(CorrespondenceError, match="unknown joint"):
        read_correspondence(f, goblin, wolf)


def test_m2m_against_the_zoo_ground_truth(cache):
    """The zoo's retargeting references (one gait on two characters): M2M needs no model;
    snakes (no legs) are skipped and listed."""
    from nmb_lightning.evaluation import groundtruth

    res = groundtruth.evaluate(None, cache, method="m2m", limit=4)
    assert res["method"] == "m2m" and res["checkpoint"] is None
    assert res["rows"] and all(r["kind"] == "retarget" for r in res["rows"])
    for r in res["rows"]:
        # within a bone length (mean bone 0.209) of the truth, and well above the exact floor
        assert r["hybrid"]["exact"] < 1e-5 < r["hybrid"]["rr"] < 0.3, r
    assert len(res["rows"]) + len(res.get("skipped", [])) <= 4


def test_the_source_sets_rotations_and_the_root_trajectory_only_when_the_root_is_paired():
    from nmb_lightning.evaluation.m2m import _projection

    proj, mask = _projection([(2, 3)], 3, 4, 13, "rotations", "cpu")
    assert mask.nonzero().flatten().tolist() == [2 * 13 + f for f in range(3, 9)]
    assert all(proj[2 * 13 + f, 3 * 13 + f] == 1 for f in range(3, 9)) and proj.sum() == 6
    _, mask = _projection([(0, 0), (2, 3)], 3, 4, 13, "rotations", "cpu")
    assert mask.nonzero().flatten().tolist() == [*range(12), *range(29, 35)]  # no contact
    _, mask = _projection([(2, 3)], 3, 4, 13, "all", "cpu")
    assert mask.sum() == 13
    with pytest.raises(ValueError, match="channels must be"):
        _projection([(2, 3)], 3, 4, 13, "positions", "cpu")


def test_examples_are_the_targets_clips_of_the_sources_action_as_in_table_c(cache):
    from nmb_lightning.evaluation.m2m import example_stems
    from nmb_lightning.evaluation.pairs import category

    pony = cache.clips["Pony"]
    walks = example_stems(pony, "Wolf/__Walk.bvh")
    assert walks and all(category(st) == "walk" for st in walks)
    others = example_stems(pony, "Wolf/__Walk.bvh", "others")
    assert others and not set(others) & set(walks)
    assert sorted(walks + others) == sorted(example_stems(pony, "x", "all"))
    with pytest.raises(ValueError, match="m2m.examples must be one of"):
        example_stems(pony, "Wolf/__Walk.bvh", "some")


def test_a_short_source_against_a_long_example_runs_its_sub_patch_levels(cache):
    """A 30-frame source with a 300-frame example: the first levels are shorter than a patch
    (nothing to match there, the source projected all the same) and the result is whole."""
    wolf, pony = _clips(cache, "Wolf"), _clips(cache, "Pony")
    pairs = derive_correspondence(cache.characters["Pony"], cache.characters["Wolf"])
    long = np.concatenate(list(pony.values()))[:300]
    lengths = pyramid_lengths(30, coarse_ratio([300], M2MConfig()), 0.75)
    assert lengths[0] < M2MConfig().patch_size and lengths[-1] == 30
    out = m2m(wolf["Wolf___Walk_0"][:30], [long], pairs, seed=0)
    assert out.shape == (30, cache.characters["Pony"].n_joints, 13) and np.isfinite(out).all()
