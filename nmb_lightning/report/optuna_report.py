"""The Optuna part of a report: best trial, parameter importances, optimisation history and the
trials' validation curves (pruned ones stop early)."""

from __future__ import annotations

import math
from pathlib import Path

from .collect import Sweep
from .plots import _COLORS, _save, plt


def load_study(sweep: Sweep):
    import optuna

    from .archive import study_storage

    info = sweep.optuna or {}
    storage = study_storage(sweep)
    if not storage:
        return None
    if storage.startswith("sqlite:///") and not Path(storage[len("sqlite:///") :]).exists():
        return None
    return optuna.load_study(study_name=info["study_name"], storage=storage)


def importances(study) -> dict[str, float]:
    """fANOVA importances (empty with fewer than two complete trials or one parameter)."""
    import optuna
    from optuna.trial import TrialState

    done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    if len(done) < 2:
        return {}
    try:
        return dict(optuna.importance.get_param_importances(study))
    except (RuntimeError, ValueError, ZeroDivisionError):
        return {}


def history_plot(study, path: Path, objective: str, direction: str) -> Path:
    from optuna.trial import TrialState

    fig, (a, b) = plt.subplots(1, 2, figsize=(10.5, 3.6))
    best, xs, ys, bx, by = math.inf if direction == "minimize" else -math.inf, [], [], [], []
    for t in study.trials:
        if t.state == TrialState.COMPLETE and t.value is not None:
            xs.append(t.number)
            ys.append(t.value)
            best = min(best, t.value) if direction == "minimize" else max(best, t.value)
            bx.append(t.number)
            by.append(best)
    a.scatter(xs, ys, color=_COLORS[0], label="complete", zorder=3)
    pr = [t for t in study.trials if t.state == TrialState.PRUNED and t.intermediate_values]
    if pr:
        a.scatter(
            [t.number for t in pr],
            [t.intermediate_values[max(t.intermediate_values)] for t in pr],
            marker="x",
            color=_COLORS[3],
            label="pruned (last reported)",
            zorder=3,
        )
    if bx:
        a.step(bx, by, where="post", color="k", lw=1, label="best so far")
    a.set_xlabel("trial")
    a.set_ylabel(objective)
    a.set_title("optimisation history", fontsize=10)
    a.grid(alpha=0.3)
    a.legend(fontsize=8)
    for t in study.trials:
        if t.intermediate_values:
            steps = sorted(t.intermediate_values)
            b.plot(
                steps,
                [t.intermediate_values[s] for s in steps],
                ls="--" if t.state == TrialState.PRUNED else "-",
                lw=1.1,
                marker="o",
                ms=3,
                color=_COLORS[t.number % len(_COLORS)],
                label=f"trial {t.number}",
            )
    b.set_xlabel("step")
    b.set_ylabel("reported value (pruning)")
    b.set_title("intermediate values (dashed: pruned)", fontsize=10)
    b.grid(alpha=0.3)
    if len(study.trials) <= 12:
        b.legend(fontsize=7)
    return _save(fig, path)


def section(sweep: Sweep, figures: Path, rel) -> list[str]:
    """Markdown lines of the study section; ``rel`` makes figure paths relative to the report."""
    from optuna.trial import TrialState

    info = sweep.optuna or {}
    lines = ["## Optuna study", ""]
    lines.append(
        f"Study `{info.get('study_name')}` on `{info.get('storage')}`: "
        f"{info.get('direction')} `{info.get('objective')}`; trial states "
        + ", ".join(f"{k} {v}" for k, v in (info.get("states") or {}).items() if v)
        + "."
    )
    lines.append("")
    if "best_params" in info:
        job = Path(str(info.get("best_job_dir"))).name
        lines += [
            f"**Best trial {info['best_trial']}**: {info['objective']} = "
            f"{info['best_value']:.4f} (job `{job}`)",
            "",
            "| parameter | best value |",
            "|---|---|",
        ]
        lines += [f"| `{k}` | {v} |" for k, v in info["best_params"].items()]
        lines.append("")
    study = load_study(sweep)
    if study is None:
        lines.append(
            "(the study's storage is not reachable from here: importances and history omitted)"
        )
        return lines
    imp = importances(study)
    if imp:
        lines += ["| parameter | importance (fANOVA) |", "|---|---|"]
        lines += [f"| `{k}` | {v:.3f} |" for k, v in imp.items()]
        lines.append("")
    lines += [
        "| trial | state | value | "
        + " | ".join(f"`{k}`" for k in _names(study))
        + " | last step |",
        "|---|---|---|" + "---|" * len(_names(study)) + "---|",
    ]
    for t in study.trials:
        last = max(t.intermediate_values) if t.intermediate_values else "–"
        value = "–" if t.value is None else f"{t.value:.4f}"
        params = " | ".join(_fmt(t.params.get(k, "–")) for k in _names(study))
        lines.append(f"| {t.number} | {t.state.name.lower()} | {value} | {params} | {last} |")
    lines.append("")
    png = history_plot(
        study,
        figures / "optuna_history.png",
        str(info.get("objective")),
        str(info.get("direction", "minimize")),
    )
    lines += [f"![optimisation history]({rel(png)})", ""]
    pruned = len(study.get_trials(deepcopy=False, states=(TrialState.PRUNED,)))
    pruner = ((sweep.multirun.get("hydra") or {}).get("sweeper") or {}).get("pruner") or {}
    lines.append(f"{pruned} trial(s) pruned (pruner `{pruner.get('_target_', 'none')}`).")
    return lines


def _names(study) -> list[str]:
    return sorted({k for t in study.trials for k in t.params})


def _fmt(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)
