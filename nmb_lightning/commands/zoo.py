"""``nmb-zoo``: the command of :mod:`nmb_lightning.zoo.generate`."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from ..zoo.generate import generate_zoo


def main(argv: list[str] | None = None) -> int:
    """Command-line entry: generate the zoo into a folder and print a one-line summary."""
    parser = argparse.ArgumentParser(
        prog="python -m nmb_lightning.commands.zoo",
        description="Write the procedural creature zoo.",
    )
    parser.add_argument("out_dir", help="folder to write (created if needed)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument(
        "--frames-scale", type=float, default=1.0, help="multiply every clip length (default 1)"
    )
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    index = generate_zoo(args.out_dir, seed=args.seed, frames_scale=args.frames_scale)
    zoo = json.loads((Path(args.out_dir) / "zoo.json").read_text("utf-8"))
    frames = sum(c["frames"] for c in zoo["clips"])
    print(
        f"zoo seed {args.seed}: {len(zoo['characters'])} characters, {len(zoo['clips'])} clips "
        f"({frames} frames), {len(index['entries'])} ground-truth clips in "
        f"{time.perf_counter() - t0:.1f} s -> {args.out_dir}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
