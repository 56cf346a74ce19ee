"""Shared fixtures: where the real data lives and small generated BVH texts."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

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
