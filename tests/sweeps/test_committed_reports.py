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
