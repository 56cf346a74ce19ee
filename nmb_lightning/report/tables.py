"""Group a sweep's jobs by the settings that vary, average the replicates, and lay the results
out as the paper's tables (setting rows; FID, Proximity, Jerk ratio, IntraDivDiff columns)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .collect import REPLICATE_KEYS, Job, Sweep

# (metric key in the evaluation record, column title, what "best" means)
EVAL_METRICS = (
    ("fid", "FID ↓", "min"),
    ("fid_own", "FID own encoder ↓", "min"),
    ("proximity", "Proximity ↓", "min"),
    ("jerk_ratio", "Jerk ratio ~1", "one"),
    ("jerk_median", "Jerk ratio median ~1", "one"),
    ("intra_div_diff", "IntraDivDiff ↓", "min"),
)
# Reference rows: scored by the same code on the same pairs, shown under each method's table
# (what "good" is on these pairs), never ranked against the models.
REFERENCES = {
    "nla_euler": "NLA crossfade (Euler)",
    "nla_quaternion": "NLA crossfade (quaternion)",
    "gt": "ground-truth windows",
}
# The paper's row names for the settings it reports.
LABELS = {
    ("ablation", "none"): "Full",
    ("ablation", "wo_rot"): "w/o Rot",
    ("ablation", "wo_vel"): "w/o Vel",
    ("ablation", "only_rot"): "Rot only",
    ("ablation", "only_vel"): "Vel only",
    ("schedule", "ease"): "Ease 1.0",
    ("schedule", "linear"): "Linear",
    ("schedule", "ease2"): "Ease 2.0",
    ("schedule", "constant"): "Constant",
}


@dataclass
class Cell:
    mean: float
    err: float | None  # ± value (see Table.err_kind)
    n: int  # replicates (jobs) behind the mean

    def text(self, digits: int = 3) -> str:
        if not math.isfinite(self.mean):
            return "–"
        s = f"{self.mean:.{digits}f}"
        if self.err is None or not math.isfinite(self.err):
            return s
        return f"{s} ± {self.err:.{digits}f}"


@dataclass
class Group:
    key: tuple[tuple[str, str], ...]
    jobs: list[Job]
    label: str = ""
    reference: str = ""  # a reference method's rows: that method, over every job of the sweep

    @property
    def done(self) -> list[Job]:
        return [j for j in self.jobs if j.status == "done"]


@dataclass
class Table:
    setting: str
    method: str
    rows: list[tuple[Group, dict[str, Cell]]] = field(default_factory=list)
    err_kind: str = ""


def label(key: Sequence[tuple[str, str]]) -> str:
    if not key:
        return "all jobs"
    return ", ".join(LABELS.get((k.split(".")[-1], v), f"{k}={v}") for k, v in key)


def group_jobs(sweep: Sweep, replicates: Sequence[str] = REPLICATE_KEYS) -> list[Group]:
    """One group per combination of the varying overrides that are not replicates."""
    keys = [k for k in sweep.varying() if k not in replicates]
    groups: dict[tuple, Group] = {}
    for job in sweep.jobs:
        key = tuple((k, job.params.get(k, "")) for k in keys)
        groups.setdefault(key, Group(key, [], label(key))).jobs.append(job)
    return list(groups.values())


def _aggregate(values: list[float], spreads: list[float | None]) -> Cell:
    """Across replicates: mean ± std (n >= 2). One replicate: its own spread over pairs."""
    v = np.asarray(values, dtype=float)
    if len(v) >= 2:
        return Cell(float(v.mean()), float(v.std(ddof=1)), len(v))
    return Cell(float(v[0]), spreads[0], 1)


def _metrics(r: dict) -> dict:
    """A result's metrics, plus the Jerk ratio's median as a column of its own."""
    m = dict(r["metrics"])
    if "median" in m.get("jerk_ratio", {}):
        m["jerk_median"] = {"mean": m["jerk_ratio"]["median"]}
    return m


def _results(job: Job) -> dict[tuple[str, str], dict]:
    """(setting, method) -> metrics of a job's evaluation record."""
    return {(r["setting"], r["method"]): _metrics(r) for r in (job.record or {}).get("results", [])}


def _cells(jobs: list[Job], results: dict[int, dict], combo: tuple[str, str]) -> dict[str, Cell]:
    cells: dict[str, Cell] = {}
    for name, _, _ in EVAL_METRICS:
        ms = [results[id(j)][combo][name] for j in jobs if name in results[id(j)].get(combo, {})]
        if ms:
            cells[name] = _aggregate(
                [m["mean"] for m in ms],
                [m.get("se" if name.startswith("fid") else "std") for m in ms],
            )
    return cells


def rc_in(results: dict[int, dict], job: Job, setting: str) -> bool:
    """Whether ``job`` evaluated any reference method in ``setting``."""
    return any((setting, ref) in results[id(job)] for ref in REFERENCES)


def eval_tables(groups: list[Group]) -> list[Table]:
    """One table per (setting, method) in the evaluation records, one row per group; the
    reference methods of a setting (NLA, ground truth) join each of its tables as rows over
    all jobs instead of tables of their own."""
    results = {id(j): _results(j) for g in groups for j in g.done}
    combos = list(dict.fromkeys(c for r in results.values() for c in r))
    methods = {s for s, m in combos if m not in REFERENCES}
    reps = max(len(g.done) for g in groups)
    err_kind = (
        "± std over replicates"
        if reps >= 2
        else "± over pairs as the paper: SE for FID, std for the others"
    )
    every = [j for g in groups for j in g.done]
    tables = []
    for combo in combos:
        if combo[1] in REFERENCES and combo[0] in methods:
            continue
        t = Table(*combo, err_kind=err_kind)
        for g in groups:
            cells = _cells(g.done, results, combo)
            loss = [j.flat["val/loss"] for j in g.done if "val/loss" in j.flat]
            if loss:
                cells["val/loss"] = _aggregate(loss, [None])
            t.rows.append((g, cells))
        if combo[1] not in REFERENCES:
            # a reference method does not depend on the model (but for an own-encoder FID):
            # the first job's evaluation, with its spread over pairs
            first = [j for j in every if rc_in(results, j, combo[0])][:1]
            for ref, title in REFERENCES.items():
                rc = (combo[0], ref)
                if rc in combos and first:
                    g = Group((), first, title, reference=ref)
                    t.rows.append((g, _cells(first, results, rc)))
        tables.append(t)
    return tables


def _ranks(t: Table, name: str, goal: str) -> dict[int, int]:
    """Row index -> 1 (best) / 2 (second best) for one column."""
    scored = []
    for i, (g, cells) in enumerate(t.rows):
        if g.reference:
            continue
        c = cells.get(name)
        if c is not None and math.isfinite(c.mean):
            scored.append((abs(c.mean - 1.0) if goal == "one" else c.mean, i))
    if len(scored) < 2:
        return {}
    scored.sort()
    out = {scored[0][1]: 1}
    if len(scored) >= 3:
        out[scored[1][1]] = 2
    return out


def markdown(t: Table) -> str:
    cols = [*EVAL_METRICS, ("val/loss", "val/loss ↓", "min")]
    cols = [c for c in cols if any(c[0] in cells for _, cells in t.rows)]
    ranks = {name: _ranks(t, name, goal) for name, _, goal in cols}
    lines = [
        "| setting | jobs | " + " | ".join(title for _, title, _ in cols) + " |",
        "|---|---|" + "---|" * len(cols),
    ]
    for i, (g, cells) in enumerate(t.rows):
        parts = []
        for name, _, _ in cols:
            c = cells.get(name)
            s = c.text() if c else "–"
            rank = ranks[name].get(i)
            parts.append(f"**{s}**" if rank == 1 else f"<u>{s}</u>" if rank == 2 else s)
        n_done, n_all = len(g.done), len(g.jobs)
        jobs = f"{n_done}" if n_done == n_all else f"{n_done}/{n_all}"
        lines.append(
            f"| {f'*{g.label}*' if g.reference else g.label} | {jobs} | " + " | ".join(parts) + " |"
        )
    return "\n".join(lines)


def csv_rows(tables: list[Table]) -> list[dict]:
    rows = []
    for t in tables:
        for g, cells in t.rows:
            row = {
                "setting": t.setting,
                "method": g.reference or t.method,
                "group": g.label,
                **{k: v for k, v in g.key},
                "jobs_done": len(g.done),
                "jobs": len(g.jobs),
            }
            for name, c in cells.items():
                row[f"{name}_mean"] = c.mean
                row[f"{name}_err"] = "" if c.err is None else c.err
                row[f"{name}_n"] = c.n
            rows.append(row)
    return rows


def probe_rows(groups: list[Group]) -> list[tuple[str, str, dict]]:
    """(group label, task, {chance, k1.., mean over replicates}) for the k-NN latent probes."""
    out = []
    for g in groups:
        probes = [j.record["probes"] for j in g.done if j.record and j.record.get("probes")]
        for task in ("group", "action"):
            rs = [p[task] for p in probes if task in p]
            if rs:
                keys = ("chance", "k1", "k5", "k15", "k30")
                out.append(
                    (
                        g.label,
                        task,
                        {k: float(np.mean([r[k] for r in rs])) for k in keys}
                        | {"classes": rs[0]["classes"], "n": len(rs)},
                    )
                )
    return out
