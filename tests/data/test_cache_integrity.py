"""A cache whose files no longer match its manifest is refused before training reads it, naming
the file and the command that rebuilds the cache (issue 30)."""

from __future__ import annotations

import json
import shutil
import sys

import numpy as np
import pytest

from nmb_lightning.data.cache import NAMES_FILE, CacheError, open_cache

from .. import cli
from ..conftest import REPO


@pytest.fixture
def cache(zoo_cache, tmp_path):
    out = tmp_path / "cache"
    shutil.copytree(zoo_cache, out)
    return out


def _a_clip(cache):
    return sorted((cache / "characters" / "Wolf" / "clips").glob("*.npy"))[0]


def test_the_manifest_lists_every_file_with_its_size_and_digest(cache):
    files = json.loads((cache / "manifest.json").read_text())["files"]
    clip = _a_clip(cache)
    rel = clip.relative_to(cache).as_posix()
    assert files[rel][0] == clip.stat().st_size and len(files[rel][1]) == 32
    assert NAMES_FILE in files and "characters/Wolf/character.json" in files
    open_cache(cache, verify="digest")  # a cache as written passes


def test_a_truncated_clip_is_named_with_the_rebuild_command(cache):
    clip = _a_clip(cache)
    clip.write_bytes(clip.read_bytes()[:-100])
    with pytest.raises(CacheError) as err:
        open_cache(cache)
    msg = str(err.value)
    assert msg.startswith(f"{clip}: has ") and "the manifest says" in msg
    assert "python -m nmb_lightning.preprocess raw_dir=" in msg and f"out_dir={cache}" in msg


def test_a_clip_changed_in_place_is_caught_by_its_digest_before_training(cache, tmp_path):
    clip = _a_clip(cache)
    x = np.load(clip)
    x[0, 0, 0] += 1.0  # same size, other content
    np.save(clip, x)
    open_cache(cache, verify="size")  # size alone cannot see it
    with pytest.raises(CacheError, match="differs from what the manifest recorded"):
        open_cache(cache, verify="digest")
    res = cli.run(
        [
            sys.executable,
            "-m",
            "nmb_lightning.train",
            "data=cache",
            f"data.cache_dir={cache}",
            "data.embedder=zeros",
            "logger=none",
            "trainer.max_steps=1",
            f"hydra.run.dir={tmp_path / 'run'}",
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 2 and "Traceback" not in res.stderr
    line = res.stderr.strip().splitlines()[-1]
    assert line.startswith(f"error: {clip}: differs") and "overwrite=true" in line
    assert not (tmp_path / "run" / "checkpoints").exists()


def test_an_unreadable_clip_array_names_the_file(cache):
    c = open_cache(cache)
    clip = _a_clip(cache)
    stem = clip.stem
    clip.write_bytes(b"\x93NUMPY garbage")
    with pytest.raises(CacheError, match=f"{clip}: unreadable clip array .*rebuild it with"):
        c.load_clip("Wolf", stem)
