"""``nmb-addon``: the command of :mod:`nmb_lightning.blender.addon`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..blender.addon import DEFAULT_OUT, build


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m nmb_lightning.commands.addon")
    sub = parser.add_subparsers(dest="command", required=True)
    b = sub.add_parser("build", help="write the add-on zip")
    b.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"default {DEFAULT_OUT}")
    args = parser.parse_args(argv)
    path = build(args.out)
    print(f"wrote {path} (install: Blender > Edit > Preferences > Add-ons > Install...)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
