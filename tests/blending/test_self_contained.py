"""A checkpoint is a model you can share: with the training cache and data gone, it blends a
trained character's BVH files (with the training normalisation) and an unseen skeleton's."""

from __future__ import annotations

import os
import re
import shutil
import sys

import numpy as np
import pytest

from nmb_lightning.blending import CheckpointError, SubjectError, blend_clips, load_checkpoint
from nmb_lightning.motion import load_bvh

from .. import cli
from ..conftest import _train_tiny

FAST = dict(steps=3, gif=False, overlap=20)


def _renamed_skeleton(src, dst):
    """The same BVH with every joint renamed: a skeleton the model never saw."""
    text = src.read_text()
    text = re.sub(r"^(\s*(?:ROOT|JOINT)\s+)(\S+)", r"\1Unseen_\2", text, flags=re.M)
    dst.parent.mkdir(parents=True, exist_ok=True)
    dst.write_text(text)
    return dst


def test_blends_from_the_checkpoint_alone(tmp_path):
    root = tmp_path / "train"
    ckpt = _train_tiny(root, root / "run")
    wolf = root / "data" / "zoo" / "seed_0" / "Wolf"
    files = tmp_path / "user" / "Wolf"  # the user's own copy of the character's BVH files
    shutil.copytree(wolf, files)
    unseen = _renamed_skeleton(files / "__Run.bvh", tmp_path / "user" / "Other" / "run.bvh")
    walk, run = str(files / "__Walk.bvh"), str(files / "__Run.bvh")

    with_cache = blend_clips(
        load_checkpoint(ckpt),
        walk,
        run,
        tmp_path / "a",
        names_dir=tmp_path / "side_a",
        **FAST,
    )
    shared = tmp_path / "shared" / "model.ckpt"  # only the checkpoint travels
    shared.parent.mkdir()
    shutil.copyfile(ckpt, shared)
    shutil.rmtree(root)

    model = load_checkpoint(shared)
    assert "Wolf" in model.config.characters
    alone = blend_clips(model, walk, run, tmp_path / "b", names_dir=tmp_path / "side_b", **FAST)
    # the training normalisation came with the checkpoint: the same blend, bit for bit
    np.testing.assert_array_equal(alone.ref.character.mean, model.config.characters["Wolf"].mean)
    np.testing.assert_array_equal(alone.ref.character.mean, with_cache.ref.character.mean)
    np.testing.assert_array_equal(alone.result.features, with_cache.result.features)
    assert load_bvh(tmp_path / "b" / "blend.bvh").n_frames == alone.result.timeline.n_out

    cross = blend_clips(
        model, walk, str(unseen), tmp_path / "c", names_dir=tmp_path / "side_b", **FAST
    )
    assert cross.result.timeline.mode == "cross"
    assert cross.tgt.character.names[0].startswith("Unseen_")
    assert load_bvh(tmp_path / "c" / "blend.bvh").n_joints == alone.ref.character.n_joints

    # a cached clip needs the cache: one clear message, naming the override
    with pytest.raises(SubjectError, match="no dataset cache is at hand.*cache_dir="):
        blend_clips(
            model,
            "Wolf/Wolf___Walk_0",
            run,
            tmp_path / "d",
            names_dir=tmp_path / "side_b",
            **FAST,
        )
    with pytest.raises(CheckpointError, match="training cache .* is not on this machine"):
        model.open_cache(required=True)

    # the CLI, from an empty folder, with a data folder of this machine's own
    empty = tmp_path / "empty"
    empty.mkdir()
    env = {**os.environ, "NMB_DATA_DIR": str(tmp_path / "mine"), "WANDB_MODE": "offline"}
    res = cli.run(
        [
            sys.executable,
            "-m",
            "nmb_lightning.blend",
            f"ckpt_path={shared}",
            f"ref={walk}",
            f"tgt={unseen}",
            "steps=2",
            "gif=false",
            f"hydra.run.dir={empty / 'out'}",
        ],
        cwd=empty,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    assert (empty / "out" / "blend.bvh").exists()
    # the file's joint-name embeddings are kept beside the user's data, nothing else
    adhoc = tmp_path / "mine" / "cache" / "adhoc"
    assert [p.name for p in adhoc.iterdir()] == ["names-zeros.npz"]
