"""Shipped models: a training checkpoint exported to a weights-only file loads by path or by
``pretrained:<name>`` and blends as the checkpoint did."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import torch

from nmb_lightning import pretrained
from nmb_lightning.blending import CheckpointError, blend_clips, load_checkpoint

FAST = dict(steps=3, gif=False, overlap=20)


def test_an_exported_model_is_small_weights_only_and_blends_as_its_checkpoint(tiny_run, tmp_path):
    out = pretrained.export_weights(tiny_run["ckpt"], tmp_path / "m.pt", {"note": "tiny"})
    payload = torch.load(out, weights_only=True)
    assert set(payload) == {"state_dict", "nmb", "record", "global_step"}
    assert all(k.startswith("net.") for k in payload["state_dict"])
    assert payload["nmb"]["cache_dir"] is None and payload["nmb"]["source"]["zoo_seed"] == 0
    assert out.stat().st_size < tiny_run["ckpt"].stat().st_size / 2  # no optimiser states

    wolf = tiny_run["zoo"] / "Wolf"
    files = tmp_path / "user" / "Wolf"
    shutil.copytree(wolf, files)
    walk, run = str(files / "__Walk.bvh"), str(files / "__Run.bvh")
    a = blend_clips(load_checkpoint(tiny_run["ckpt"]), walk, run, tmp_path / "a", **FAST)
    b = blend_clips(load_checkpoint(out), walk, run, tmp_path / "b", **FAST)
    np.testing.assert_allclose(a.result.features, b.result.features, atol=1e-6)


def test_an_unknown_shipped_name_is_one_line_listing_the_names():
    with pytest.raises(CheckpointError, match=r"pretrained:nope: no such shipped model \(choose "):
        load_checkpoint("pretrained:nope")


@pytest.mark.skipif(
    not (pretrained.HERE / "zoo.pt").is_file(), reason="the shipped zoo model is not built yet"
)
def test_the_shipped_zoo_model_blends_zoo_bvh_files_without_training(tiny_run, tmp_path):
    model = load_checkpoint("pretrained:zoo")
    assert (pretrained.HERE / "zoo.pt").stat().st_size <= 10 * 2**20
    assert model.config.characters  # BVH files of its characters need no cache
    assert model.config.net["parameterization"] == "v"
    wolf = tiny_run["zoo"] / "Wolf"  # the same procedural zoo it was trained on
    res = blend_clips(
        model, str(wolf / "__Walk.bvh"), str(wolf / "__Run.bvh"), tmp_path / "out", **FAST
    )
    assert np.isfinite(res.result.features).all() and (tmp_path / "out" / "blend.bvh").is_file()


@pytest.mark.slow
@pytest.mark.skipif(
    not (pretrained.HERE / "zoo.pt").is_file(), reason="the shipped zoo model is not built yet"
)
def test_two_first_blends_on_a_fresh_data_folder_share_one_zoo_cache(tmp_path):
    """A new user's first two ``blend ckpt_path=pretrained:zoo`` commands and an ``evaluate``
    at once, on an empty data folder: one generates and preprocesses the zoo under the
    folder's lock, the others wait for it; both blends come out the same (seeded), the
    evaluation writes its record, and the cache passes its digests."""
    import os
    import subprocess
    import sys

    from nmb_lightning.data.cache import open_cache

    from .. import cli
    from ..conftest import REPO

    env = {**os.environ, "NMB_DATA_DIR": str(tmp_path / "data")}
    procs = [
        cli.Popen(
            [
                sys.executable,
                "-m",
                "nmb_lightning.blend",
                "ckpt_path=pretrained:zoo",
                "ref=Wolf/Wolf___Walk_0",
                "tgt=Wolf/Wolf___Run_0",
                "steps=3",
                "gif=false",
                f"hydra.run.dir={tmp_path / name}",
            ],
            cwd=REPO,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for name in ("a", "b")
    ]
    evaluate = [
        sys.executable,
        "-m",
        "nmb_lightning.evaluate",
        "ckpt_path=pretrained:zoo",
        "settings=[in_skel]",
        "methods=[nla_euler]",
        "pairs.limit=1",
        "steps=2",
        "probes=false",
        "groundtruth=false",
        f"out_dir={tmp_path / 'c'}",
        f"hydra.run.dir={tmp_path / 'c'}",
    ]
    procs.append(
        cli.Popen(
            evaluate, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
    )
    for p in procs:
        _, err = p.communicate(timeout=900)
        assert p.returncode == 0, err[-2000:]
    a, b = ((tmp_path / n / "blend.bvh").read_bytes() for n in ("a", "b"))
    assert a == b and len(a) > 1000
    assert json.loads((tmp_path / "c" / "metrics.json").read_text())["results"][0]["pairs"] == 1
    cache = open_cache(tmp_path / "data" / "cache" / "zoo", verify="digest")
    assert len(cache.characters) == 14
