"""Command line of the benchmark suite (see :mod:`nmb_lightning.bench`)."""

from __future__ import annotations

import os

# Benchmarks measure one core unless told otherwise; set before numpy/torch load their pools.
for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, os.environ.get("NMB_BENCH_THREADS", "1"))

import argparse  # noqa: E402
import datetime  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import socket  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

from . import REGISTRY, Result  # noqa: E402
from . import anchor as _anchor  # noqa: E402,F401
from . import blend as _blend  # noqa: E402,F401  (each module registers its benchmarks)
from . import evaluate as _evaluate  # noqa: E402,F401
from . import gpu as _gpu  # noqa: E402,F401
from . import metrics as _metrics  # noqa: E402,F401
from . import motion as _motion  # noqa: E402,F401
from . import network as _network  # noqa: E402,F401
from . import preprocess as _preprocess  # noqa: E402,F401
from . import scale as _scale  # noqa: E402,F401
from . import soak as _soak  # noqa: E402,F401
from . import train as _train  # noqa: E402,F401


def _table(rows: list[Result]) -> str:
    head = f"{'benchmark':<34} {'median':>12} {'min':>12} {'max':>12}  {'unit':<10} ratio"
    lines = [head, "-" * len(head)]
    for r in rows:
        ratio = f"{r.ratio:.2f}x vs {r.compared_to}" if r.ratio is not None else ""
        lines.append(
            f"{r.bench + '/' + r.name:<34} {r.median:>12.4g} {r.min:>12.4g} "
            f"{r.max:>12.4g}  {r.unit:<10} {ratio}"
        )
        if r.note:
            lines.append(f"{'':<36}{r.note}")
    return "\n".join(lines)


def _cuda() -> bool:
    try:
        import torch

        return torch.cuda.is_available()
    except ImportError:
        return False


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m nmb_lightning.bench", description="Run nmb-lightning benchmarks."
    )
    parser.add_argument(
        "names", nargs="*", default=["all"], help=f"benchmarks to run: {', '.join(REGISTRY)} or all"
    )
    parser.add_argument("--repeats", type=int, default=7, help="timed runs per figure")
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("reports/bench"),
        help="folder for the JSON record (default reports/bench)",
    )
    parser.add_argument("--no-save", action="store_true", help="print only")
    parser.add_argument("--list", action="store_true", help="list the benchmarks and stop")
    args = parser.parse_args(argv)
    from ..utils.allocator import active

    print(f"allocator: {active()} (NMB_ALLOCATOR={os.environ.get('NMB_ALLOCATOR', 'auto')})")
    if args.list:
        print("benchmarks:", " ".join(REGISTRY))
        return 0
    names = list(REGISTRY) if "all" in args.names else args.names
    if "all" in args.names and not _cuda():
        names = [n for n in names if n != "gpu"]  # `all` on a CPU machine: everything else
    unknown = [n for n in names if n not in REGISTRY]
    if unknown:
        print(
            f"error: unknown benchmark(s) {', '.join(unknown)}; choose from "
            f"{', '.join(REGISTRY)} or all",
            file=sys.stderr,
        )
        return 2
    from ..utils.runs import provenance

    started = provenance("nmb_lightning.bench", argv)  # the code the figures start on
    rows: list[Result] = []
    for name in names:
        try:
            rows += REGISTRY[name](args.repeats)
        except FileNotFoundError as exc:
            print(f"error: {name}: {exc}", file=sys.stderr)
            return 2
    print(_table(rows))
    if not args.no_save:
        machine = f"{socket.gethostname()}-{os.cpu_count()}cpu"
        path = args.out / f"{datetime.date.today().isoformat()}-{machine}.json"
        record = json.loads(path.read_text()) if path.exists() else {"results": {}}
        record.update(
            machine=machine,
            python=platform.python_version(),
            processor=platform.processor() or platform.machine(),
            threads=os.environ.get("OMP_NUM_THREADS"),
            allocator=active(),
        )
        for r in rows:
            record["results"][f"{r.bench}/{r.name}"] = {**r.as_dict(), **started}
        from ..utils.fs import atomic_write_text

        atomic_write_text(path, json.dumps(record, indent=2) + "\n")
        print(f"\nwritten to {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
