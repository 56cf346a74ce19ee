"""``python -m nmb_lightning.report <sweep_dir> [--name NAME]``: a sweep's tables and plots.

Reads every job of a Hydra multirun (train or evaluate; an Optuna study too), groups jobs by the
overrides that vary (replicates such as ``seed`` averaged) and writes ``reports/<name>.md`` and
``.csv`` with figures in ``reports/<name>/``, and the jobs' records in ``reports/<name>/runs/``
(see :mod:`.archive`): ``python -m nmb_lightning.report reports/<name>/runs --name <name>``
rebuilds the same tables. A report of uncommitted code says so at its top.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import os
import platform
import shutil
import statistics
import sys
import time
from pathlib import Path

from .archive import archive, read_source
from .collect import REPLICATE_KEYS, ReportError, Sweep, load_sweep


def _code(sweep: Sweep) -> str:
    """The commits the jobs recorded (job.json), else this checkout's, said as such."""
    from ..utils.runs import code_version

    recorded = sorted({j.info["git"] for j in sweep.jobs if j.info.get("git")})
    if recorded:
        return ", ".join(f"`{c}`" for c in recorded) + " (recorded by the jobs)"
    return (
        f"not recorded by the jobs (a sweep older than job.json); this report was built at "
        f"`{code_version()}`"
    )


def _command(sweep: Sweep) -> str:
    hydra = sweep.multirun.get("hydra") or {}
    task = (hydra.get("overrides") or {}).get("task") or []
    extra = (hydra.get("overrides") or {}).get("hydra") or []
    extra = [o for o in extra if not o.startswith("hydra.mode")]
    return " ".join(["python -m nmb_lightning." + sweep.task, "-m", *extra, *task])


def _when(sweep: Sweep) -> tuple[str, str, float]:
    first = sweep.dir / "multirun.yaml"  # rewritten by a resumed sweep: the jobs know better
    starts = [j.info["started"] for j in sweep.jobs if "started" in j.info]
    start = min(
        starts
        + [
            first.stat().st_mtime
            if first.exists()
            else min(j.dir.stat().st_mtime for j in sweep.jobs)
        ]
    )
    ends = [
        (j.dir / n).stat().st_mtime
        for j in sweep.jobs
        for n in ("done.json", "failed.json")
        if (j.dir / n).exists()
    ]
    end = max(ends) if ends else start
    fmt = "%Y-%m-%d %H:%M:%S UTC"
    return time.strftime(fmt, time.gmtime(start)), time.strftime(fmt, time.gmtime(end)), end - start


def _machine() -> str:
    import torch

    return (
        f"{platform.machine()}, {os.cpu_count()} CPU threads, torch {torch.__version__}, "
        f"Python {platform.python_version()}"
    )


def sweep_facts(sweep: Sweep) -> dict:
    """What the manifest says that the records alone do not keep: recorded by an archive,
    read off the live sweep otherwise."""
    recorded = read_source(sweep.dir)
    if recorded:
        return recorded
    start, end, seconds = _when(sweep)
    return {
        "sweep_dir": str(sweep.dir.resolve()),
        "start": start,
        "end": end,
        "seconds": seconds,
        "machine": _machine(),
        "code": _code(sweep),
    }


def manifest(sweep: Sweep, facts: dict | None = None) -> list[str]:
    facts = facts or sweep_facts(sweep)
    start, end, seconds = facts["start"], facts["end"], facts["seconds"]
    data = sorted(
        {
            str((j.record or {}).get("cache") or (j.config.get("data") or {}).get("raw_dir"))
            for j in sweep.jobs
            if j.record or j.config.get("data")
        }
    )
    ckpts = facts.get("checkpoints") or [
        f"`{j.dir.name}`: `{j.checkpoint}`" for j in sweep.jobs if j.checkpoint
    ]
    secs = [j.info["seconds"] for j in sweep.jobs if "seconds" in j.info]
    states = {
        s: sum(j.status == s for j in sweep.jobs) for s in ("done", "pruned", "failed", "missing")
    }
    lines = [
        "## Manifest",
        "",
        f"- command: `{_command(sweep)}`",
        f"- sweep directory: `{facts['sweep_dir']}`",
        f"- code: git {facts['code']}",
        f"- started {start}, last job finished {end} ({seconds / 60:.1f} min wall clock)",
        "- jobs: "
        + ", ".join(f"{v} {k}" for k, v in states.items() if v)
        + (
            f"; {sum(secs) / 60:.1f} min of job time, median "
            f"{statistics.median(secs) / 60:.1f} min a job"
            if secs
            else ""
        ),
        f"- machine: {facts['machine']}",
        "- data: " + ", ".join(f"`{d}`" for d in data if d and d != "None"),
    ]
    if ckpts:
        lines.append(
            "- checkpoints: "
            + "; ".join(ckpts[:12])
            + (f"; ... ({len(ckpts)} in all)" if len(ckpts) > 12 else "")
        )
    failed = [j for j in sweep.jobs if j.status == "failed"]
    for j in failed:
        lines.append(f"- job {j.num} failed: {j.error}")
    return lines


def build(
    sweep_dir: str | Path,
    name: str | None = None,
    out_dir: str | Path = "reports",
    replicates: tuple[str, ...] = REPLICATE_KEYS,
    strip: bool = True,
    keep_records: bool = True,
) -> Path:
    """Write ``<out_dir>/<name>.md`` and ``.csv`` (+ figures in ``<out_dir>/<name>/`` and,
    with ``keep_records``, the jobs' records in ``<out_dir>/<name>/runs/``)."""
    from ..utils.fs import atomic_write_text
    from . import plots
    from .tables import csv_rows, eval_tables, group_jobs, markdown, probe_rows

    sweep = load_sweep(sweep_dir)
    facts = sweep_facts(sweep)
    from_records = bool(read_source(sweep.dir))
    name = name or (sweep.dir.parent.name if from_records else sweep.dir.name)
    out = Path(out_dir)
    figures = out / name
    md_path = out / f"{name}.md"
    if not from_records:  # the checkpoints' paths, as the live sweep has them
        facts["checkpoints"] = [
            f"`{j.dir.name}`: `{j.checkpoint}`" for j in sweep.jobs if j.checkpoint
        ]

    def rel(p: Path) -> str:
        return os.path.relpath(p, md_path.parent)

    groups = group_jobs(sweep, replicates)
    tables = eval_tables(groups)
    varying = [k for k in sweep.varying() if k not in replicates]
    reps = [k for k in sweep.varying() if k in replicates]
    lines = [
        f"# {name}",
        "",
        f"{len(sweep.jobs)} {sweep.task} jobs in `{facts['sweep_dir']}`; rows vary "
        + (", ".join(f"`{k}`" for k in varying) or "nothing")
        + ("; averaged over " + ", ".join(f"`{k}`" for k in reps) if reps else "")
        + ".",
        "Bold: best, underlined: second best (↓ lower is better, ~1 closest to 1).",
        "",
    ]
    if "+dirty" in facts["code"] or "not recorded" in facts["code"]:
        lines[2:2] = [
            f"> **Not traceable to a commit**: code {facts['code']}. Re-run the sweep "
            "from a clean checkout before quoting these figures.",
            "",
        ]
    for t in tables:
        refs = any(g.reference for g, _ in t.rows)
        note = (
            " Reference rows (italics): the first job's evaluation, ± over its pairs (SE for"
            " FID, std for the others); they do not depend on the model but for the"
            " own-encoder FID (the NLA crossfades do depend on the blend schedule: in a"
            " schedule sweep they are the first job's)."
            if refs
            else ""
        )
        lines += [
            f"## {t.setting} / {t.method}",
            "",
            markdown(t),
            "",
            f"Mean {t.err_kind}.{note}",
            "",
        ]
        png = plots.metric_bars(t, figures / f"metrics_{t.setting}_{t.method}.png")
        lines += [f"![metrics {t.setting} {t.method}]({rel(png)})", ""]
    if not tables and any(j.flat for j in sweep.jobs):
        lines += [
            "## Final validation loss",
            "",
            "| setting | jobs | val/loss ↓ |",
            "|---|---|---|",
        ]
        for g in groups:
            vals = [j.flat["val/loss"] for j in g.done if "val/loss" in j.flat]
            if vals:
                import numpy as np

                lines.append(f"| {g.label} | {len(vals)} | {np.mean(vals):.4f} |")
        lines.append("")
    curves = plots.training_curves(groups, figures / "training_curves.png")
    if curves:
        lines += ["## Training curves", "", f"![training curves]({rel(curves)})", ""]
    probes = probe_rows(groups)
    if probes:
        lines += [
            "## Latent k-NN probes",
            "",
            "| setting | probe | classes | chance | F1 k=1 | k=5 | k=15 | k=30 |",
            "|---|---|---|---|---|---|---|---|",
        ]
        lines += [
            f"| {lab} | {task} | {r['classes']} | {r['chance']:.2f} | {r['k1']:.2f} | "
            f"{r['k5']:.2f} | {r['k15']:.2f} | {r['k30']:.2f} |"
            for lab, task, r in probes
        ]
        png = plots.probe_plot(probes, figures / "probes.png")
        lines += ["", f"![k-NN probes]({rel(png)})", ""]
    tsne = plots.copy_tsne(groups, figures)
    if tsne:
        lines += [
            "## Latent t-SNE",
            "",
            " ".join(f"![{lab}]({rel(p)})" for lab, p in tsne),
            "",
            "Left to right: " + ", ".join(lab for lab, _ in tsne) + ".",
            "",
        ]
    if strip:
        kept = sweep.dir.parent / "blend_strip.png"
        if from_records:  # no checkpoints in the records: the strip their report drew
            png = None
            if facts.get("strip_steps") and kept.exists():
                png, strip_steps = figures / "blend_strip.png", int(facts["strip_steps"])
                if kept.resolve() != png.resolve():
                    figures.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(kept, png)
        else:  # drawn from the frames each evaluation kept: the model is not run again
            png, strip_steps = plots.blend_strip(groups, figures / "blend_strip.png")
            facts["strip_steps"] = strip_steps if png else None
        if png:
            lines += [
                "## Blend frames",
                "",
                f"First in-skeleton benchmark pair of each setting ({strip_steps} DDIM "
                "steps), stills from just before to just after the transition.",
                "",
                f"![blend strip]({rel(png)})",
                "",
            ]
    if sweep.optuna:
        from .optuna_report import section

        lines += section(sweep, figures, rel) + [""]
    lines += manifest(sweep, facts)
    if keep_records and not from_records:
        archive(sweep, figures / "runs", facts)
    if keep_records or from_records:
        runs = f"{name}/runs"  # where the records sit beside the report
        lines += [
            f"- records: `{runs}` (rebuild: `python -m nmb_lightning.report "
            f"reports/{runs} --name {name}`)"
        ]
    atomic_write_text(md_path, "\n".join(lines) + "\n")
    rows = csv_rows(tables)
    if rows:
        fields = list(dict.fromkeys(k for r in rows for k in r))
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
        atomic_write_text(out / f"{name}.csv", buf.getvalue())
    return md_path


def _rewrite(folder: Path, stem: str, what: str, render) -> int:
    """``<stem>.md`` of ``folder`` again from its ``<stem>.json`` record."""
    from ..utils.fs import atomic_write_text

    src = folder / f"{stem}.json"
    if not src.is_file():
        print(f"error: {src}: no {what} record", file=sys.stderr)
        return 2
    md = src.with_suffix(".md")
    atomic_write_text(md, render(json.loads(src.read_text())) + "\n")
    print(f"wrote {md}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m nmb_lightning.report",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument(
        "sweep_dir", help="a multirun directory (multirun/DATE/TIME or an Optuna study's folder)"
    )
    ap.add_argument("--name", help="report name (default: the folder's name)")
    ap.add_argument("--out", default="reports", help="where the report goes (default: reports)")
    ap.add_argument(
        "--replicates",
        default=",".join(REPLICATE_KEYS),
        help="overrides averaged over rather than reported as rows (default: %(default)s)",
    )
    ap.add_argument("--no-strip", action="store_true", help="skip the blend-frame strip")
    ap.add_argument(
        "--evaluation",
        action="store_true",
        help="sweep_dir is one evaluation run: write its metrics.md again from its metrics.json",
    )
    ap.add_argument(
        "--diagnostics",
        action="store_true",
        help="sweep_dir holds a diagnostics.json (evaluation.diagnostics --out): write its "
        "diagnostics.md",
    )
    ap.add_argument(
        "--curve",
        action="store_true",
        help="sweep_dir holds a curve.json (evaluation.curve): write its curve.md",
    )
    args = ap.parse_args(argv)
    if args.curve:
        from ..evaluation.curve import render as render_curve

        return _rewrite(Path(args.sweep_dir), "curve", "learning-curve", render_curve)
    if args.diagnostics:
        from ..evaluation.diagnostics import render as render_diagnostics

        return _rewrite(Path(args.sweep_dir), "diagnostics", "diagnostics", render_diagnostics)
    if args.evaluation:
        from ..evaluation.runner import render

        return _rewrite(Path(args.sweep_dir), "metrics", "evaluation", render)
    try:
        md = build(
            args.sweep_dir,
            args.name,
            args.out,
            tuple(k for k in args.replicates.split(",") if k),
            not args.no_strip,
        )
    except (ReportError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {md}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
