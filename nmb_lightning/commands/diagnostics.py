"""``nmb-diagnostics``: the command of :mod:`nmb_lightning.evaluation.diagnostics`."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..evaluation.diagnostics import diagnose_checkpoint, diagnose_files, format_rows


def main(argv: list[str] | None = None) -> int:
    from ..blending.pipeline import engine_options
    from ..utils.fs import atomic_write_text
    from ..utils.runs import provenance

    started = provenance("nmb_lightning.commands.diagnostics", argv)  # the code it starts on

    parser = argparse.ArgumentParser(prog="python -m nmb_lightning.commands.diagnostics")
    parser.add_argument("checkpoints", nargs="+", help="checkpoints (or pretrained:<name>)")
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--pairs", type=int, default=8, help="in-skeleton pairs (walk→run)")
    parser.add_argument("--cache-dir", default=None, help="default: the training cache")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--invert-from", type=int, default=0, help="inversion's first index")
    parser.add_argument("--keep-input", action="store_true", help="inpaint the pure zones")
    parser.add_argument("--feather", type=int, default=0, help="with --keep-input: frames")
    parser.add_argument(
        "--from-crossfade",
        type=float,
        default=0.0,
        help="with --keep-input: share of steps from the crossfade",
    )
    parser.add_argument(
        "--files",
        nargs="+",
        default=None,
        metavar="BVH",
        help="REF TGT [REF TGT ...]: blend these BVH files (path[@start:stop]) instead of the "
        "cache's pairs, one row per pair, their GIFs into --blend-dir",
    )
    parser.add_argument("--blend-dir", type=Path, default=Path("outputs/diagnostics"))
    parser.add_argument("--out", type=Path, default=None, help="also write the JSON record")
    args = parser.parse_args(argv)
    named = []
    if args.files is not None and len(args.files) % 2:
        parser.error("--files takes pairs: REF TGT [REF TGT ...]")
    options = engine_options(vars(args))  # the engine's inference options the flags set
    try:
        if args.files:
            for ckpt in args.checkpoints:
                pairs = list(zip(args.files[::2], args.files[1::2], strict=True))
                rec = diagnose_files(
                    ckpt,
                    pairs,
                    args.blend_dir,
                    args.steps,
                    args.seed,
                    **options,
                )
                for row in rec["per_pair"]:
                    named.append((f"{ckpt}: {row['folder']}", {**row, "pairs": 1}))
        for ckpt in [] if args.files else args.checkpoints:
            named.append(
                (
                    str(ckpt),
                    diagnose_checkpoint(
                        ckpt,
                        args.steps,
                        args.pairs,
                        args.cache_dir,
                        args.seed,
                        **options,
                    ),
                )
            )
    except (FileNotFoundError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(format_rows(named))
    if args.out:
        record = {
            "_provenance": started,
            **dict(named),
        }
        atomic_write_text(args.out, json.dumps(record, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
