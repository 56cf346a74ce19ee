"""``nmb-curve``: the command of :mod:`nmb_lightning.evaluation.curve`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..evaluation.curve import curve, render, write


def main(argv: list[str] | None = None) -> int:
    from ..utils.runs import provenance

    ap = argparse.ArgumentParser(prog="python -m nmb_lightning.commands.curve", description=__doc__)
    ap.add_argument("run_dir", type=Path, help="a training run folder (with checkpoints/)")
    ap.add_argument("--steps", type=int, default=20, help="DDIM steps (default 20)")
    ap.add_argument("--diag-pairs", type=int, default=8, help="pairs for the diagnostics")
    ap.add_argument("--fid-ckpt", type=Path, default=None, help="FID encoder (default: last)")
    ap.add_argument("--out", type=Path, default=None, help="default: RUN_DIR/curve")
    ap.add_argument(
        "--fractions",
        default=None,
        help="only the checkpoints nearest these fractions of the run, e.g. 0.1,0.25,0.5,1",
    )
    ap.add_argument("overrides", nargs="*", help="extra evaluate overrides, e.g. threads=1")
    args = ap.parse_intermixed_args(argv)
    started = provenance("nmb_lightning.commands.curve", argv)  # the code it starts on
    out = args.out or args.run_dir / "curve"
    try:
        fractions = [float(f) for f in args.fractions.split(",")] if args.fractions else None
        record = curve(
            args.run_dir, out, args.steps, args.diag_pairs, args.fid_ckpt, args.overrides, fractions
        )
    except (FileNotFoundError, ValueError, RuntimeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    record["_provenance"] = started
    write(record, out, args.run_dir)
    print(render(record))
    print(f"wrote {out / 'curve.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
