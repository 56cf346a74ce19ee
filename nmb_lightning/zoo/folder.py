"""The embedded default data: the procedural creature zoo, generated once into the data folder."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from ..utils.fs import atomic_dir

ZOO_MARKER = "zoo.json"


def zoo_raw_dir(data_dir: Path, seed: int = 0) -> Path:
    return Path(data_dir).expanduser() / "zoo" / f"seed_{seed}"


def ensure_zoo(data_dir: Path, seed: int = 0) -> Path:
    """The zoo's raw BVH folder, generated on first use (and again when the generator's
    version moved on; the cache then sees new inputs and re-preprocesses them).

    It is generated into a temporary sibling and renamed into place, so an interrupted
    generation never leaves a partial zoo that looks complete.
    """
    from .generate import VERSION, generate_zoo

    target = zoo_raw_dir(data_dir, seed)
    marker = target / ZOO_MARKER
    if marker.exists():
        try:
            made_by = json.loads(marker.read_text()).get("version")
            if made_by == VERSION:
                return target
            print(f"{target}: made by zoo generator v{made_by}, regenerating with v{VERSION}")
        except ValueError:
            pass
        shutil.rmtree(target)
    with atomic_dir(target) as tmp:
        generate_zoo(tmp, seed=seed)
    return target
