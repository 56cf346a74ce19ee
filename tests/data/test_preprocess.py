"""Preprocessing: the shared Truebones folder, re-runs, bad files, interruption, AnyTop import."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys

import numpy as np
import pytest

from nmb_lightning.data.cache import CacheError, open_cache
from nmb_lightning.data.preprocess import PreprocessError, preprocess, select_subset
from nmb_lightning.motion import bvh_to_features

from .. import cli
from ..conftest import REPO, requires_shared

pytestmark = requires_shared
CHARACTERS = {"Chicken", "Coyote", "Crab", "Elephant", "Goat", "Scorpion", "Skunk"}


def _cache_digest(root) -> str:
    h = hashlib.sha256()
    for p in sorted((root / "characters").rglob("*")):
        if p.is_file() and p.suffix in (".npy", ".bvh"):
            h.update(p.name.encode())
            h.update(p.read_bytes())
    return h.hexdigest()


@pytest.fixture(scope="module")
def truebones_cache(shared_data, tmp_path_factory):
    out = tmp_path_factory.mktemp("cache")
    summary = preprocess(shared_data / "truebones", out, embedder="zeros", progress=False)
    return out, summary


def test_every_character_processed(truebones_cache, shared_data):
    out, summary = truebones_cache
    assert {r.name for r in summary.results if r.status == "done"} == CHARACTERS
    cache = open_cache(out)
    assert set(cache.characters) == CHARACTERS
    chicken = cache.characters["Chicken"]
    assert chicken.source.endswith("Chicken_TPOSE.bvh")
    assert len(cache.clips["Chicken"]) == 3  # the T-pose file conditions, it is not a motion
    assert chicken.names[0] == "Bip01_Pelvis"  # redundant root fixed
    assert [c.frame_range for c in cache.clips["Crab"]] == [(0, 200), (200, 384)]  # split, A.6
    # the cached clip is the canonical feature array of its BVH slice
    x = cache.load_clip("Chicken", "Chicken_Chicken_Walk_0")
    ref = bvh_to_features(shared_data / "truebones/Chicken/Chicken_Walk.bvh")
    np.testing.assert_allclose(x, ref, atol=1e-5)
    assert chicken.rest_features.shape == (40, 13) and chicken.relations.shape == (40, 40)
    assert chicken.std.min() > 0 and np.isfinite(chicken.mean).all()
    assert chicken.embeddings.shape == (40, cache.embedding_dim)
    text = "\n".join(summary.lines())
    assert "7 characters" in text and "11 clips" in text


def test_second_run_does_nothing(truebones_cache, shared_data):
    out, _ = truebones_cache
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}
    again = preprocess(shared_data / "truebones", out, embedder="zeros", progress=False)
    assert not again.changed
    assert all(r.status == "up to date" for r in again.results)
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()} == before
    assert "nothing to do" in "\n".join(again.lines())


def test_settings_clash_and_version_check(truebones_cache, shared_data, tmp_path):
    out, _ = truebones_cache
    with pytest.raises(PreprocessError, match="other settings"):
        preprocess(shared_data / "truebones", out, embedder="minilm", progress=False)
    with pytest.raises(CacheError, match="embedder"):
        open_cache(out, expect={"embedder": "minilm"})
    copy = tmp_path / "old"
    shutil.copytree(out, copy)
    manifest = json.loads((copy / "manifest.json").read_text())
    manifest["version"] = 0
    (copy / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(CacheError, match="rebuild it with: python -m nmb_lightning.preprocess"):
        open_cache(copy)
    with pytest.raises(CacheError, match="no dataset cache"):
        open_cache(tmp_path / "nothing")


def test_malformed_files_are_skipped_and_listed(shared_data, tmp_path):
    raw = tmp_path / "raw"
    shutil.copytree(shared_data / "truebones/Chicken", raw / "Chicken")
    (raw / "Chicken/__Broken.bvh").write_text("HIERARCHY\nROOT Hips\n{\n")
    (raw / "Chicken/__Binary.bvh").write_bytes(b"\x00\x01garbage")
    (raw / "Ghost").mkdir()
    (raw / "Ghost/__Bad.bvh").write_text("HIERARCHY\n")
    summary = preprocess(raw, tmp_path / "cache", embedder="zeros", progress=False)
    text = "\n".join(summary.lines())
    assert "Chicken/__Broken.bvh: truncated hierarchy" in text
    assert "Chicken/__Binary.bvh: contains NUL bytes" in text
    assert "character Ghost has no usable clip" in text
    cache = open_cache(tmp_path / "cache")
    assert set(cache.characters) == {"Chicken"}
    assert cache.manifest["empty_characters"] == {"Ghost": "no readable BVH file"}
    with pytest.raises(PreprocessError, match="__Binary.bvh"):
        preprocess(raw, tmp_path / "strict", embedder="zeros", strict=True, progress=False)


def _cli(args, env=None, check=True, kill_after_writes: int = 0):
    env = {
        **os.environ,
        "NMB_DATA_DIR": str(env.pop("data"))
        if env and "data" in env
        else os.environ.get("NMB_DATA_DIR", "/tmp"),
        **(env or {}),
    }
    runner = ["tests.kill", "writes", str(kill_after_writes)] if kill_after_writes else []
    res = cli.run(
        [sys.executable, "-m", *runner, "nmb_lightning.preprocess", *args],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    if check:
        assert res.returncode == 0, res.stderr
    return res


@pytest.mark.parametrize("kill_after", [1, 4, 9])
def test_killed_run_resumes_to_identical_cache(shared_data, tmp_path, truebones_cache, kill_after):
    out = tmp_path / "cache"
    args = [
        f"raw_dir={shared_data / 'truebones'}",
        f"out_dir={out}",
        "embedder=zeros",
        "workers=1",
        "progress=false",
    ]
    killed = _cli(args, check=False, kill_after_writes=kill_after)
    assert killed.returncode == -9  # SIGKILL mid-run
    with pytest.raises(CacheError):
        open_cache(out)  # nothing trusts a half-made cache
    res = _cli(args)
    assert "processed" in res.stdout
    open_cache(out)
    assert _cache_digest(out) == _cache_digest(truebones_cache[0])


def test_cli_reports_user_errors_in_one_line(tmp_path):
    res = _cli(
        [f"raw_dir={tmp_path / 'missing'}", f"out_dir={tmp_path / 'c'}", "embedder=zeros"],
        check=False,
    )
    assert res.returncode == 2
    assert res.stderr.strip().count("\n") == 0 and "no such folder" in res.stderr
    res = _cli([f"raw_dir={tmp_path}", f"out_dir={tmp_path / 'c'}", "subset=fishes"], check=False)
    assert res.returncode == 2 and "unknown subset 'fishes'" in res.stderr


def test_unseen_single_character_folder(shared_data, tmp_path):
    raw = tmp_path / "Human"
    raw.mkdir()
    for f in ("dataset-1_walk_normal_002.bvh", "dataset-1_run_normal_001.bvh"):
        shutil.copy(shared_data / "humanoid" / f, raw / f)
    summary = preprocess(
        raw,
        tmp_path / "cache",
        embedder="zeros",
        progress=False,
        face_joints=["UpperLeg_R", "UpperLeg_L", "UpperArm_R", "UpperArm_L"],
    )
    assert [r.status for r in summary.results] == ["done"]
    cache = open_cache(tmp_path / "cache")
    assert cache.characters["Human"].n_joints == 27 and len(cache.clips["Human"]) == 2


def test_subsets():
    groups = {"Chicken": "bipeds", "Crab": "millipeds", "Anaconda": "snakes", "Rat": "quadrupeds"}
    names = sorted(groups)
    assert select_subset(names, groups, "bipeds") == ["Chicken"]
    assert select_subset(names, groups, "millipeds_snakes") == ["Anaconda", "Crab"]
    assert select_subset(names, groups, "all_clean") == ["Anaconda", "Chicken", "Crab"]
    with pytest.raises(PreprocessError, match="unknown subset"):
        select_subset(names, groups, "birds")


def test_anytop_import(shared_data, truebones_cache, tmp_path):
    """A folder laid out as AnyTop writes it imports with its features unchanged."""
    out, _ = truebones_cache
    rec = open_cache(out).characters["Scorpion"]
    src = tmp_path / "anytop"
    (src / "motions").mkdir(parents=True)
    ref = np.load(shared_data / "anytop_processed/Scorpion___SlowForward_837.npy")
    np.save(src / "motions/Scorpion___SlowForward_837.npy", ref)
    cond = {
        "Scorpion": {
            "tpos_first_frame": rec.rest_features,
            "joint_relations": rec.relations,
            "joints_graph_dist": rec.distances,
            "object_type": "Scorpion",
            "parents": rec.parents,
            "offsets": rec.offsets,
            "joints_names": list(rec.names),
            "kinematic_chains": rec.kinematic_chains,
            "mean": rec.mean,
            "std": rec.std,
        }
    }
    np.save(src / "cond.npy", cond, allow_pickle=True)
    from nmb_lightning.data.anytop import import_anytop

    import_anytop(src, tmp_path / "cache", embedder="zeros")
    cache = open_cache(tmp_path / "cache")
    np.testing.assert_allclose(
        cache.load_clip("Scorpion", "Scorpion___SlowForward_837"), ref, atol=1e-6
    )
    assert cache.characters["Scorpion"].face_joints == (58, 29, 20, 25)
