"""Running Blender headless (``blender -b``) with the scripts in this folder.

Blender is optional: it checks that our BVH files open in the tool animators use, and (later)
runs the paper's classical NLA baseline. Install it with the Debian package ``blender``.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import tempfile
from importlib import resources
from pathlib import Path


def blender_executable() -> str | None:
    return shutil.which("blender")


def run_script(script: str, args: list[str], timeout: float = 300.0) -> subprocess.CompletedProcess:
    """Run one of this folder's scripts in a factory-settings headless Blender."""
    exe = blender_executable()
    if exe is None:
        raise FileNotFoundError("blender is not on PATH (Debian: apt-get install blender)")
    path = resources.files("nmb_lightning.blender").joinpath(script)
    cmd = [exe, "-b", "--factory-startup", "--python", str(path), "--", *args]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if res.returncode != 0:
        raise RuntimeError(f"blender failed on {script}: {res.stderr.strip()[-400:]}")
    return res


def import_bvh_in_blender(bvh: str | Path, frames: list[int]) -> dict:
    """Import ``bvh`` with Blender's own importer; bone names, action range and world-space
    bone heads at the given 0-based frames."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "heads.json"
        run_script("import_check.py", [str(bvh), str(out), *map(str, frames)])
        return json.loads(out.read_text())
