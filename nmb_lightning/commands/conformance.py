"""``nmb-conformance``: the command of :mod:`nmb_lightning.evaluation.conformance`."""

from __future__ import annotations

import sys
from pathlib import Path

import torch

from ..evaluation.conformance import VARIANTS, format_table, golden_dir, run_checks


def main(argv: list[str] | None = None) -> int:

    paths = [Path(p) for p in (argv if argv is not None else sys.argv[1:])]
    if not paths:
        paths = [golden_dir() / f for f in VARIANTS.values()]
    missing = [p for p in paths if not p.is_file()]
    if missing:
        print(f"error: {missing[0]}: no such golden file (set NMB_SHARED_DATA)", file=sys.stderr)
        return 2
    torch.set_num_threads(1)
    results = {p.stem.removeprefix("nmb_reference_golden_"): run_checks(p) for p in paths}
    print(format_table(results))
    bad = [f"{n}: {c.name}" for n, cs in results.items() for c in cs if not c.ok]
    if bad:
        print("outside tolerance: " + "; ".join(bad), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
