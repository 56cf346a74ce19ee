"""``nmb-groundtruth``: the command of :mod:`nmb_lightning.evaluation.groundtruth`."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..blending.checkpoint import load_checkpoint
from ..evaluation.groundtruth import evaluate, markdown, table


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m nmb_lightning.commands.groundtruth", description=__doc__.split("\n")[0]
    )
    p.add_argument("ckpt", nargs="?")
    p.add_argument("--steps", type=int, default=20)
    p.add_argument(
        "--spacing",
        choices=("ddim", "even"),
        default="ddim",
        help="which of the 100 steps a shorter chain keeps (default: the reference's)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--limit", type=int, default=None)
    p.add_argument("--cache-dir", default=None, help="the zoo cache (default: the training one)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--out", type=Path, default=None)
    p.add_argument(
        "--render",
        type=Path,
        nargs="+",
        default=None,
        help="saved --out JSON files to render instead of running",
    )
    p.add_argument("--markdown", type=Path, default=None, help="write a markdown report")
    a = p.parse_args(argv)
    from ..utils.fs import atomic_write_text
    from .common import run_user_task

    if a.render:
        results = [json.loads(f.read_text()) for f in a.render]
        text = markdown(results)
        if a.markdown:
            atomic_write_text(a.markdown, text + "\n")
        print(text)
        return 0
    if not a.ckpt:
        p.error("give a checkpoint (or --render saved results)")

    def task() -> int:
        from ..utils.runs import provenance

        started = provenance("nmb_lightning.commands.groundtruth", argv)  # the code it starts on
        model = load_checkpoint(a.ckpt, a.device)
        res = evaluate(
            model,
            model.open_cache(a.cache_dir, required=True),
            steps=a.steps,
            seed=a.seed,
            limit=a.limit,
            device=a.device,
            options={"spacing": a.spacing},
        )
        res.update(started)
        print(table(res))
        if a.out:
            atomic_write_text(a.out, json.dumps(res, indent=1) + "\n")
        if a.markdown:
            atomic_write_text(a.markdown, markdown([res]) + "\n")
        return 0

    return run_user_task(task)


if __name__ == "__main__":
    sys.exit(main())
