"""A run's learning curve in blend terms: the metrics and jitter diagnostics per checkpoint.

``python -m nmb_lightning.commands.curve RUN_DIR [--steps 20] [--out DIR]``

For every step checkpoint of ``RUN_DIR/checkpoints`` (``step*.ckpt``): the in-skeleton walk→run
protocol (ours with DDIM inversion, the NLA crossfade and the ground-truth windows as reference
rows, the zoo's ground-truth blend/retarget errors), FID in one fixed encoder (the run's last
checkpoint unless ``--fid-ckpt``, so the rows are comparable), and the jitter diagnostics of
:mod:`.diagnostics`. Each checkpoint's evaluation is a normal evaluation folder under
``OUT/step_NNNNNNN`` (skipped when already there: an interrupted curve resumes); ``OUT/curve.json``
is the record, ``curve.md`` its table (``python -m nmb_lightning.report OUT --curve`` writes it
again) and ``curve.png`` the plot, with the run's validation loss beside.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import torch

#: (key, header, format) of each column of the table, in order
COLUMNS = (
    ("step", "step", "{:d}"),
    ("fraction", "of run", "{:.0%}"),
    ("val_loss", "val/loss", "{:.3f}"),
    ("fid", "FID ↓", "{:.2f}"),
    ("proximity", "Proximity ↓", "{:.3f}"),
    ("jerk_ratio", "Jerk ratio (mean)", "{:.1f}"),
    ("jerk_median", "Jerk ratio (median)", "{:.1f}"),
    ("gt_blend", "GT blend error ↓", "{:.3f}"),
    ("gt_retarget", "GT retarget error ↓", "{:.3f}"),
    ("t0_error", "t=0 error", "{:.3f}"),
    ("t0_error_zero_input", "t=0 error, input zeroed", "{:.3f}"),
    ("noise_std", "inverted noise std", "{:.1f}"),
    ("pure_ref_error", "pure-ref error", "{:.3f}"),
    ("jitter_ratio", "jitter ratio", "{:.1f}"),
    ("pure_jerk_ratio", "pure-zone jerk ratio", "{:.1f}"),
)


def step_checkpoints(run_dir: Path) -> list[tuple[int, Path]]:
    """(step, path) of the run's ``step*.ckpt``, in step order."""
    found = []
    for p in sorted((Path(run_dir) / "checkpoints").glob("step*.ckpt")):
        digits = p.stem.removeprefix("step")
        if digits.isdigit():
            found.append((int(digits), p))
    return sorted(found)


def val_losses(run_dir: Path) -> dict[int, float]:
    """step -> val/loss of the run's CSV log (empty when there is none)."""
    from ..utils.runs import logged_metrics

    return dict(logged_metrics(run_dir).get("val/loss", []))


def _at_step(values: dict[int, float], step: int) -> float:
    """The value logged for the checkpoint of ``step`` (Lightning logs a validation after
    step k's update as k − 1); NaN when none was, never a neighbour's (issue 29)."""
    for s in (step, step - 1):
        if s in values:
            return values[s]
    return float("nan")


def inference_options(overrides: list[str]) -> dict:
    """The engine options (:func:`~..blending.pipeline.engine_options`) that evaluate
    overrides set, for the diagnostics too."""
    from omegaconf import OmegaConf

    from ..blending.pipeline import engine_options

    return engine_options(OmegaConf.from_dotlist(list(overrides)))


def run_evaluation(ckpt: Path, out: Path, steps: int, fid_ckpt: Path, extra: list[str]) -> dict:
    """The in-skeleton walk→run protocol of ``ckpt`` into ``out`` (kept if already there), in
    this process; ``extra``: evaluate overrides (``key=value``)."""
    from omegaconf import OmegaConf

    from .runner import evaluate, evaluation_config

    record = out / "metrics.json"
    threads = OmegaConf.from_dotlist(list(extra)).get("threads")
    if threads:  # also when the evaluation is kept: the diagnostics after it run alike
        torch.set_num_threads(int(threads))
    if not record.exists():
        cfg = evaluation_config(
            OmegaConf.from_dotlist(list(extra)),
            ckpt_path=str(ckpt),
            fid_ckpt=str(fid_ckpt),
            settings=["in_skel"],
            methods=["ours_ddim", "nla_euler", "gt"],
            steps=steps,
            pairs={"category": "walk_run"},
            probes=False,
            out_dir=str(out),
        )
        out.mkdir(parents=True, exist_ok=True)
        evaluate(cfg)
    return json.loads(record.read_text())


def summarise(record: dict) -> dict[str, dict]:
    """method -> the curve's figures of one evaluation record."""
    from .runner import flat_metrics

    flat = flat_metrics(record)
    out = {}
    for r in record["results"]:
        m = r["metrics"]
        out[r["method"]] = {
            "pairs": r["pairs"],
            "fid": m["fid"]["mean"],
            "proximity": m["proximity"]["mean"],
            "jerk_ratio": m["jerk_ratio"]["mean"],
            "jerk_median": m["jerk_ratio"]["median"],
        }
    out["ours_ddim"]["gt_blend"] = flat.get("eval/groundtruth/blend/rr", float("nan"))
    out["ours_ddim"]["gt_retarget"] = flat.get("eval/groundtruth/retarget/rr", float("nan"))
    return out


def curve(
    run_dir: Path,
    out: Path,
    steps: int = 20,
    diag_pairs: int = 8,
    fid_ckpt: Path | None = None,
    extra: list[str] | None = None,
    fractions: list[float] | None = None,
) -> dict:
    """The record: one row per step checkpoint, plus the reference rows of the last one."""

    ckpts = step_checkpoints(run_dir)
    if not ckpts:
        raise FileNotFoundError(f"{run_dir}: no step*.ckpt under checkpoints/")
    fid_ckpt = Path(fid_ckpt) if fid_ckpt else ckpts[-1][1]
    losses = val_losses(run_dir)
    max_steps = _max_steps(run_dir) or ckpts[-1][0]
    if fractions:  # the checkpoint nearest each fraction of the run
        wanted = {min(ckpts, key=lambda c: abs(c[0] - f * max_steps))[0] for f in fractions}
        ckpts = [c for c in ckpts if c[0] in wanted]
    rows, refs = [], {}
    for step, ckpt in ckpts:
        summary = summarise(
            run_evaluation(ckpt, out / f"step_{step:07d}", steps, fid_ckpt, extra or [])
        )
        diag = _diagnostics(ckpt, out / f"step_{step:07d}", steps, diag_pairs, extra or [])
        rows.append(
            {
                "step": step,
                "fraction": step / max_steps,
                "val_loss": _at_step(losses, step),
                "checkpoint": str(ckpt),
                **summary["ours_ddim"],
                **{
                    k: diag[k]
                    for k in (
                        "t0_error",
                        "t0_error_zero_input",
                        "noise_std",
                        "pure_ref_error",
                        "jitter_ratio",
                        "pure_jerk_ratio",
                    )
                },
                "diagnostic_pairs": diag["pairs"],
            }
        )
        refs = {m: v for m, v in summary.items() if m != "ours_ddim"}
        print(format_row(rows[-1]), flush=True)
    return {
        "run": str(run_dir),
        "steps": steps,
        "fid_checkpoint": str(fid_ckpt),
        "rows": rows,
        "references": refs,
    }


def _diagnostics(ckpt: Path, out: Path, steps: int, pairs: int, extra: list[str]) -> dict:
    """A checkpoint's diagnostics, kept beside its evaluation (``curve_diagnostics.json``) and
    reused when the same settings ask again, as the evaluation is."""
    from .diagnostics import diagnose_checkpoint

    opts = inference_options(extra)
    settings = {"steps": steps, "pairs": pairs, **opts}
    path = out / "curve_diagnostics.json"
    if path.exists():
        kept = json.loads(path.read_text())
        if kept.get("settings") == settings:
            return kept["diagnostics"]
    diag = diagnose_checkpoint(ckpt, steps, pairs, **opts)
    from ..utils.fs import atomic_write_text

    record = {"settings": settings, "diagnostics": diag}
    atomic_write_text(path, json.dumps(record, indent=1) + "\n")
    return diag


def _max_steps(run_dir: Path) -> int | None:
    cfg = Path(run_dir) / "config.yaml"
    if not cfg.exists():
        return None
    from omegaconf import OmegaConf

    value = OmegaConf.select(OmegaConf.load(cfg), "trainer.max_steps")
    return int(value) if isinstance(value, int) and value > 0 else None


def _cell(fmt: str, value) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    return fmt.format(value)


def format_row(row: dict) -> str:
    return "| " + " | ".join(_cell(f, row.get(k)) for k, _, f in COLUMNS) + " |"


FLAT_SLOPE = 1e-3  # |log-log slope| below this: a flat series (no power law to extrapolate)
MAX_EXTRAPOLATED_STEPS = 1e12


def power_fit(steps: list[float], values: list[float]) -> tuple[float, float] | None:
    """(a, b) of values ≈ a·steps^b, least squares in log-log; None with < 3 usable points."""
    pts = [(s, v) for s, v in zip(steps, values, strict=True) if s > 0 and v > 0]
    if len(pts) < 3:
        return None
    b, log_a = np.polyfit(np.log([p[0] for p in pts]), np.log([p[1] for p in pts]), 1)
    return float(np.exp(log_a)), float(b)


def trend(record: dict, key: str = "jerk_median", factor: float = 2.0) -> str | None:
    """One sentence: the power-law trend of ``key`` and the step at which it would reach
    ``factor`` × the ground-truth windows' value (an extrapolation, said as one)."""
    rows, refs = record["rows"], record.get("references", {})
    fit = power_fit([r["step"] for r in rows], [r[key] for r in rows])
    if fit is None or "gt" not in refs:
        return None
    a, b = fit
    goal = factor * refs["gt"][key]
    text = f"Log-log fit of the {key.replace('_', ' ')} over these checkpoints: ∝ steps^{b:.2f}"
    # A flat series fits a slope of ±1e-16 by rounding alone: "falling" must mean it, and the
    # extrapolated step is computed in logs so no slope, however small, overflows.
    if b > -FLAT_SLOPE:
        return text + "; not falling, so no extrapolation."
    log_need = (math.log(goal) - math.log(a)) / b
    if log_need > math.log(MAX_EXTRAPOLATED_STEPS):
        return (
            text
            + f"; {factor:g}× the ground-truth windows' ({goal:.1f}) lies beyond "
            + (f"{MAX_EXTRAPOLATED_STEPS:.0e} steps on this trend (an extrapolation).")
        )
    need = math.exp(log_need)
    return (
        text + f"; {factor:g}× the ground-truth windows' ({goal:.1f}) would be reached near "
        f"{need:,.0f} steps if the trend held (an extrapolation, not a measurement)."
    )


def render(record: dict) -> str:
    """The curve's markdown table, then the reference rows (no model: NLA, ground truth)."""
    lines = [
        "| " + " | ".join(h for _, h, _ in COLUMNS) + " |",
        "|" + "---|" * len(COLUMNS),
        *(format_row(r) for r in record["rows"]),
        "",
        "| reference (last checkpoint's evaluation) | FID ↓ | Proximity ↓ | Jerk ratio (mean) | "
        "Jerk ratio (median) |",
        "|---|---|---|---|---|",
    ]
    for method, m in record["references"].items():
        lines.append(
            f"| {method} | {m['fid']:.2f} | {m['proximity']:.3f} | {m['jerk_ratio']:.1f} | "
            f"{m['jerk_median']:.1f} |"
        )
    for key in ("jerk_median", "jerk_ratio"):
        sentence = trend(record, key)
        if sentence:
            lines += ["", sentence]
    return "\n".join(lines)


def plot(record: dict, path: Path, run_dir: Path | None = None) -> Path:
    """val/loss (when the run's log is there) and the blend figures against the step."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = record["rows"]
    steps = np.array([r["step"] for r in rows])
    panels = [
        ("val/loss", None),
        ("Jerk ratio (mean, median)", ("jerk_ratio", "jerk_median")),
        ("FID (fixed encoder)", ("fid",)),
        ("GT joint error", ("gt_blend", "gt_retarget")),
        ("inverted noise std", ("noise_std",)),
    ]
    fig, axes = plt.subplots(1, len(panels), figsize=(3.4 * len(panels), 3.2))
    losses = val_losses(run_dir) if run_dir else {}
    for ax, (title, keys) in zip(axes, panels, strict=True):
        if keys is None:
            if losses:
                s = sorted(losses)
                ax.plot(s, [losses[k] for k in s], lw=1.2)
            else:
                ax.plot(steps, [r["val_loss"] for r in rows], "o-")
        else:
            for k in keys:
                ax.plot(steps, [r[k] for r in rows], "o-", label=k)
            refs = record["references"]
            if keys[0] in ("jerk_ratio", "fid") and "gt" in refs:
                ax.axhline(refs["gt"][keys[0]], color="k", ls=":", lw=1, label="GT windows")
            if keys[0] in ("jerk_ratio", "fid") and "nla_euler" in refs:
                ax.axhline(refs["nla_euler"][keys[0]], color="g", ls="--", lw=1, label="NLA")
            if keys[0] == "noise_std":
                ax.axhline(1.0, color="k", ls=":", lw=1, label="exact model")
            ax.legend(fontsize=7)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("step")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write(record: dict, out: Path, run_dir: Path | None = None) -> None:
    from ..utils.fs import atomic_write_text

    atomic_write_text(out / "curve.json", json.dumps(record, indent=1) + "\n")
    atomic_write_text(out / "curve.md", render(record) + "\n")
    plot(record, out / "curve.png", run_dir)
