"""Shared fixtures: where the real data lives and small generated BVH texts."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from . import cli

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = Path(os.environ.get("NMB_SHARED_DATA", REPO.parent / "shared" / "data"))


def shared_bvh_files() -> list[Path]:
    return sorted(SHARED_DATA.glob("**/*.bvh")) if SHARED_DATA.is_dir() else []


requires_shared = pytest.mark.skipif(
    not SHARED_DATA.is_dir(),
    reason=f"real data folder {SHARED_DATA} is absent (set NMB_SHARED_DATA to its path)",
)


@pytest.fixture(scope="session")
def shared_data() -> Path:
    if not SHARED_DATA.is_dir():
        pytest.skip(f"real data folder {SHARED_DATA} is absent (set NMB_SHARED_DATA)")
    return SHARED_DATA


SMALL_BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 1 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 1 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site #name: Head
    {
      OFFSET 0 0.5 0
    }
  }
  JOINT Leg
  {
    OFFSET 0.2 -1 0
    CHANNELS 3 Xrotation Yrotation Zrotation
    End Site
    {
      OFFSET 0 -1 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
0 1 0 0 0 0 10 20 30 5 5 5
0 1.1 0 5 0 0 10 20 30 5 5 5
"""


@pytest.fixture
def small_bvh() -> str:
    return SMALL_BVH


# --- the generated zoo: data every checkout has ---------------------------------------------
@pytest.fixture(scope="session")
def zoo_cache(tmp_path_factory) -> Path:
    """The procedural zoo, preprocessed with zero name embeddings (mixed topologies, 14
    characters): what training and data tests run on where ../shared/data is absent too."""
    from nmb_lightning.data.preprocess import preprocess
    from nmb_lightning.zoo.folder import ensure_zoo

    root = tmp_path_factory.mktemp("zoo")
    out = root / "cache"
    preprocess(ensure_zoo(root), out, embedder="zeros", progress=False)
    return out


# --- a tiny trained checkpoint, shared by blending and evaluation tests -------------------
def _train_tiny(root: Path, run: Path, *extra: str) -> Path:
    env = {**os.environ, "WANDB_MODE": "offline", "WANDB_SILENT": "true"}
    cmd = [
        sys.executable,
        "-m",
        "nmb_lightning.train",
        f"hydra.run.dir={run}",
        f"data.data_dir={root / 'data'}",
        "data.embedder=zeros",
        "data.batch_size=4",
        "model.net.d=32",
        "model.net.layers=1",
        "model.net.ffn=64",
        "trainer.max_steps=20",
        "trainer.val_check_interval=20",
        "trainer.limit_val_batches=1",
        "callbacks.model_checkpoint.every_n_train_steps=20",
        "validate_first=false",
        "logger=none",
        *extra,
    ]
    res = cli.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-3000:]
    ckpt = run / "checkpoints" / "last.ckpt"
    assert ckpt.exists()
    return ckpt


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> dict:
    """Train d=32, 1 layer, 20 steps on the zoo (zero name embeddings): about 30 s."""
    root = tmp_path_factory.mktemp("blend_run")
    ckpt = _train_tiny(root, root / "run")
    return {
        "ckpt": ckpt,
        "data_dir": root / "data",
        "zoo": root / "data" / "zoo" / "seed_0",
        "root": root,
    }


@pytest.fixture(scope="session")
def tiny_anytop(tiny_run) -> Path:
    """The AnyTop baseline, as tiny, on the same data."""
    return _train_tiny(tiny_run["root"], tiny_run["root"] / "anytop", "model=anytop")


@pytest.fixture(scope="session")
def tiny_model(tiny_run):
    from nmb_lightning.blending import load_checkpoint

    return load_checkpoint(tiny_run["ckpt"])
