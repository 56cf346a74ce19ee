"""The learning curve of a run: per-checkpoint blend metrics, a record that rebuilds its table."""

from __future__ import annotations

import json
import math
import sys

import pytest

from tests.conftest import REPO

from .. import cli


def test_curve_of_a_run_and_its_rebuild(tiny_run, tmp_path):
    run = tiny_run["ckpt"].parent.parent
    out = tmp_path / "curve"
    cmd = [
        sys.executable,
        "-m",
        "nmb_lightning.commands.curve",
        str(run),
        "--steps",
        "2",
        "--diag-pairs",
        "1",
        "--out",
        str(out),
        "pairs.limit=2",
        "repetitions=1",
    ]
    res = cli.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    rec = json.loads((out / "curve.json").read_text())
    (row,) = rec["rows"]  # the tiny run keeps one step checkpoint (step 20)
    assert row["step"] == 20 and row["fraction"] == 1.0
    # each figure is the one its step's own records hold (evaluation, ground truth, diagnostics)
    step = out / "step_0000020"
    metrics = json.loads((step / "metrics.json").read_text())
    ours = next(r["metrics"] for r in metrics["results"] if r["method"] == "ours_ddim")
    assert row["fid"] == ours["fid"]["mean"] and row["proximity"] == ours["proximity"]["mean"]
    assert row["jerk_ratio"] == ours["jerk_ratio"]["mean"]
    assert row["gt_retarget"] == metrics["groundtruth"]["summary"]["retarget"]["hybrid"]["rr"]
    diag = json.loads((step / "curve_diagnostics.json").read_text())["diagnostics"]
    assert diag["pairs"] == row["diagnostic_pairs"] == 1
    for key in ("t0_error", "noise_std", "pure_ref_error", "jitter_ratio"):
        assert row[key] == diag[key] and math.isfinite(row[key]), key
    assert {"nla_euler", "gt"} <= set(rec["references"])
    assert rec["references"]["gt"]["proximity"] < 1e-9
    assert (out / "curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = (out / "curve.md").read_text()
    assert table.startswith("| step | of run |") and "| 20 | 100% |" in table
    # the committed-record path: the table again from the record, byte for byte
    (out / "curve.md").unlink()
    res = cli.run(
        [sys.executable, "-m", "nmb_lightning.report", str(out), "--curve"],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr
    assert (out / "curve.md").read_text() == table
    # resumable: a second call reuses the evaluation folder (no new evaluation)
    before = (out / "step_0000020" / "metrics.json").stat().st_mtime_ns
    res = cli.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=900)
    assert (
        res.returncode == 0 and (out / "step_0000020" / "metrics.json").stat().st_mtime_ns == before
    )


def test_curve_of_a_folder_without_checkpoints_is_one_line(tmp_path):
    res = cli.run(
        [sys.executable, "-m", "nmb_lightning.commands.curve", str(tmp_path)],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert (
        res.returncode == 2
        and res.stderr.strip() == f"error: {tmp_path}: no step*.ckpt under checkpoints/"
    )


def test_trend_extrapolates_a_falling_power_law_and_only_that():
    from nmb_lightning.evaluation.curve import power_fit, trend

    steps = [1000, 2500, 5000, 10000]
    a, b = power_fit(steps, [50 * (s / 1000) ** -0.5 for s in steps])
    assert a == pytest.approx(50 * 1000**0.5) and b == pytest.approx(-0.5)
    rows = [{"step": s, "jerk_median": 50 * (s / 1000) ** -0.5} for s in steps]
    record = {"rows": rows, "references": {"gt": {"jerk_median": 3.0}}}
    # 2 x 3.0 = 6 = 50 (s/1000)^-0.5  ->  s = 1000 (50/6)^2
    assert f"{1000 * (50 / 6) ** 2:,.0f} steps" in trend(record)
    flat = {"rows": [{**r, "jerk_median": 40.0} for r in rows], "references": record["references"]}
    assert "not falling" in trend(flat)
    assert trend({"rows": rows[:2], "references": record["references"]}) is None


@pytest.mark.parametrize("slope", [-7.7e-17, 7.7e-17, -1e-5])
def test_trend_of_a_flat_series_holds_whatever_the_last_bits(monkeypatch, slope):
    """A flat series fits ±1e-16 on some numpy builds; that is flat, not a power law whose
    extrapolation overflows (the fresh-clone failure of issue 30)."""
    from nmb_lightning.evaluation import curve

    monkeypatch.setattr(curve, "power_fit", lambda steps, values: (40.0, slope))
    rows = [{"step": s, "jerk_median": 40.0} for s in (1000, 2500, 5000)]
    text = curve.trend({"rows": rows, "references": {"gt": {"jerk_median": 3.0}}})
    assert text.endswith("not falling, so no extrapolation.")


def test_trend_of_a_barely_falling_series_says_beyond_instead_of_overflowing():
    from nmb_lightning.evaluation.curve import trend

    steps = [1000, 2500, 5000, 10000]
    rows = [{"step": s, "jerk_median": 50 * (s / 1000) ** -0.01} for s in steps]
    text = trend({"rows": rows, "references": {"gt": {"jerk_median": 3.0}}})
    assert "∝ steps^-0.01" in text and "lies beyond 1e+12 steps" in text
