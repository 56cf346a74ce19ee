"""Every committed sweep report that keeps its records rebuilds from them to the same tables."""

from __future__ import annotations

from pathlib import Path

import pytest

from nmb_lightning.report.__main__ import build

REPORTS = Path(__file__).resolve().parents[2] / "reports"
ARCHIVES = sorted(p.parent for p in REPORTS.glob("*/runs/source.json"))


@pytest.mark.skipif(
    not ARCHIVES,
    reason="no committed sweep report keeps its records yet "
    "(the older reports predate records: see README)",
)
@pytest.mark.parametrize("runs", ARCHIVES, ids=[p.parent.name for p in ARCHIVES])
def test_committed_report_rebuilds_from_its_records(runs, tmp_path):
    name = runs.parent.name
    md = build(runs, name, tmp_path, keep_records=False)
    assert md.read_text() == (REPORTS / f"{name}.md").read_text()
    if (REPORTS / f"{name}.csv").exists():
        assert (tmp_path / f"{name}.csv").read_text() == (REPORTS / f"{name}.csv").read_text()


def test_committed_diagnostics_tables_rebuild_from_their_records(tmp_path):
    """reports/diagnostics/*/diagnostics.md is what its diagnostics.json renders to."""
    import json

    from nmb_lightning.evaluation.diagnostics import render

    folders = sorted(p.parent for p in REPORTS.glob("**/diagnostics.json"))
    assert folders, "no committed diagnostics record"
    for f in folders:
        record = json.loads((f / "diagnostics.json").read_text())
        assert "git" in record["_provenance"] and "command" in record["_provenance"]
        assert (f / "diagnostics.md").read_text() == render(record) + "\n", f


def test_committed_learning_curves_rebuild_from_their_records():
    """Every committed curve.md (evaluation.curve) is what its curve.json renders to."""
    import json

    from nmb_lightning.evaluation.curve import render

    folders = sorted(p.parent for p in REPORTS.glob("**/curve.json"))
    if not folders:
        pytest.skip("no committed learning curve")
    for f in folders:
        record = json.loads((f / "curve.json").read_text())
        assert "git" in record["_provenance"] and record["rows"], f
        assert (f / "curve.md").read_text() == render(record) + "\n", f
