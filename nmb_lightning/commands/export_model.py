"""``nmb-export CKPT [--name zoo]``: a training checkpoint → the weights-only model shipped in
the package (``nmb_lightning/pretrained/<name>.pt``, loadable as ``pretrained:<name>``), with
the record of how it was trained (the run's config, the commit, wall time, step)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..pretrained import HERE, MODELS, export_weights
from ..utils.runs import provenance


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="nmb-export", description=__doc__.split("\n")[0])
    p.add_argument("ckpt", type=Path)
    p.add_argument("--name", default="zoo", choices=sorted(MODELS))
    p.add_argument("--out", type=Path, default=None, help="default: the package's file")
    p.add_argument("--note", default="", help="a sentence for the record")
    a = p.parse_args(argv)
    if not a.ckpt.is_file():
        print(f"error: {a.ckpt}: no such checkpoint", file=sys.stderr)
        return 2
    run = a.ckpt.parent.parent
    cfg = run / "config.yaml"
    record = {
        **provenance("nmb_lightning.commands.export_model", argv),
        "checkpoint": a.ckpt.name,
        "config": cfg.read_text() if cfg.is_file() else None,
        "note": a.note,
    }
    out = export_weights(a.ckpt, a.out or HERE / MODELS[a.name][0], record)
    print(f"wrote {out} ({out.stat().st_size / 2**20:.2f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
