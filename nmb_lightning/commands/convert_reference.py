"""``nmb-convert-reference``: the command of :mod:`nmb_lightning.model.reference`."""

from __future__ import annotations

import sys

from ..model.reference import ReferenceWeightsError, convert_checkpoint


def main(argv: list[str] | None = None) -> int:
    import argparse

    p = argparse.ArgumentParser(
        prog="python -m nmb_lightning.commands.convert_reference",
        description="Convert a checkpoint of the released NMB code.",
    )
    p.add_argument("model", help="the reference model*.pt")
    p.add_argument("--out", required=True, help="the checkpoint to write (.ckpt)")
    p.add_argument("--args", help="the reference's args.json (default: beside the model)")
    p.add_argument("--cache-dir", help="the dataset cache to blend on (768-d name embeddings)")
    a = p.parse_args(argv)
    try:
        cfg = convert_checkpoint(a.model, a.out, args_path=a.args, cache_dir=a.cache_dir)
    except ReferenceWeightsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    net = cfg["net"]
    print(
        f"wrote {a.out}: d={net['d']} layers={net['layers']} heads={net['heads']} "
        f"pool={net['pool']} name_dim={net['name_dim']}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
