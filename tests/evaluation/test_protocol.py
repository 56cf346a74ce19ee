"""Pairs, the NLA crossfade, and `python -m nmb_lightning.evaluate` on the tiny checkpoint."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from nmb_lightning.blending import Schedule, Timeline
from nmb_lightning.evaluation import category, crossfade, make_pairs, read_pairs, write_pairs
from nmb_lightning.evaluation.protocol import EvalConfig, Evaluator

from .. import cli
from ..conftest import REPO


def evaluate_cli(*args: str, timeout: int = 900) -> subprocess.CompletedProcess:
    """``python -m nmb_lightning.evaluate <args>`` from the repository, output captured."""
    return cli.run(
        [sys.executable, "-m", "nmb_lightning.evaluate", *args],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_categories_from_file_names():
    assert category("__Walk") == "walk" and category("Dragon_Fly_Loop") == "walk"
    assert category("Raptor_Bite2") == "attack" and category("Horse_Gallop") == "run"
    assert category("Spider_Death") == "die" and category("__Idle") == "idle"
    assert category("Emote_Dance") == "other"


def test_pairs_are_deterministic_and_round_trip(tiny_model, tmp_path):
    cache = tiny_model.open_cache(required=True)
    a = make_pairs(cache, "in_skel", "all_all", 2, seed=42)
    assert a == make_pairs(cache, "in_skel", "all_all", 2, seed=42)
    assert all(r.split("/")[0] == t.split("/")[0] and r != t for r, t in a)
    x = make_pairs(cache, "x_skel", "walk_run", 1)
    assert x and all(r.split("/")[0] != t.split("/")[0] for r, t in x)
    assert all("Walk" in r and "Run" in t for r, t in x)
    write_pairs(tmp_path / "p", a)
    assert read_pairs(tmp_path / "p") == a
    with pytest.raises(ValueError, match="unknown category 'swim'"):
        make_pairs(cache, "in_skel", "swim_all")


def test_crossfade_keeps_the_pure_zones(tiny_model):
    cache = tiny_model.open_cache(required=True)
    ev = Evaluator(
        __import__("nmb_lightning.blending", fromlist=["make_engine"]).make_engine(tiny_model),
        cache,
        EvalConfig(steps=2),
    )
    ref, tgt = ev.subject("Wolf/Wolf___Walk_0"), ev.subject("Wolf/Wolf___Run_0")
    tl = Timeline(ref.n_frames, tgt.n_frames, 30, "in_skel")
    alpha = tl.alpha(Schedule("linear"))
    from nmb_lightning.motion import positions_from_features

    for variant in ("euler", "quaternion"):
        _, pos, feats = crossfade(ref, tgt, tl, alpha, variant)
        s, e = tl.transition
        assert pos.shape[0] == tl.n_out and feats.shape == (tl.n_out - 1, *ref.features.shape[1:])
        np.testing.assert_allclose(pos[:s], positions_from_features(ref.features)[:s], atol=1e-5)
        t_pos = positions_from_features(tgt.features)
        rel = lambda p: p - p[:, :1]  # noqa: E731  (the root trajectory is lerped, not aligned)
        np.testing.assert_allclose(rel(pos[e:]), rel(t_pos[e - s :]), atol=1e-5)


def test_evaluate_cli_writes_the_tables(tiny_run, tmp_path):
    out = tmp_path / "eval"
    res = evaluate_cli(
        f"ckpt_path={tiny_run['ckpt']}",
        "steps=2",
        "repetitions=2",
        "pairs.n_per_skel=1",
        "pairs.limit=2",
        f"hydra.run.dir={out}",
    )
    assert res.returncode == 0, res.stderr[-3000:]
    rec = json.loads((out / "metrics.json").read_text())
    rows = {(r["setting"], r["method"]) for r in rec["results"]}
    assert {
        ("in_skel", "ours_ddim"),
        ("in_skel", "nla_euler"),
        ("in_skel", "gt"),
        ("cross", "ours_ddim"),
        ("cross", "ours_ddpm"),
        ("retarget", "ours_ddpm"),
        ("retarget", "m2m"),
    } <= rows
    gt = next(r for r in rec["results"] if r["method"] == "gt")["metrics"]
    assert gt["proximity"]["mean"] < 1e-9  # a real window of a pool clip: its own neighbour
    jr = gt["jerk_ratio"]
    assert jr["q1"] <= jr["median"] <= jr["q3"]
    for r in rec["results"]:
        m = r["metrics"]
        # M2M skips (and lists) a pair whose skeletons share no leg; every other row has both
        assert r["pairs"] + len(r.get("skipped", [])) == 2 and m["fid"]["n"] == r["pairs"]
        assert r["method"] == "m2m" or r["pairs"] == 2
        if r["pairs"]:
            assert np.isfinite(m["fid"]["mean"]) and np.isfinite(m["jerk_ratio"]["mean"])
            # the per-character breakdown scores each pair by its first sample: where a pair
            # has one sample (in_skel) the overall mean lies within the characters' means
            per = [c["proximity"] for c in r["per_character"].values()]
            assert per and all(np.isfinite(per))
            if r["setting"] == "in_skel":
                assert min(per) - 1e-12 <= m["proximity"]["mean"] <= max(per) + 1e-12
            if r["method"] != "gt":  # generated motion is no clip of the pool
                assert m["proximity"]["mean"] > 1e-6
    n_samples = {
        r["method"]: r["metrics"]["jerk_ratio"]["n"]
        for r in rec["results"]
        if r["setting"] == "cross"
    }
    assert n_samples["ours_ddpm"] == 4  # 2 pairs x 2 repetitions, each scored
    assert (out / "pairs" / "in_skel" / "ref.txt").exists()
    assert "| in_skel | ours_ddim | 2 |" in res.stdout
    # the zoo's ground-truth errors reach the flat metrics a study can optimise
    from nmb_lightning.evaluation.runner import flat_metrics

    flat = flat_metrics(rec)
    summary = rec["groundtruth"]["summary"]
    assert set(summary) and {f"eval/groundtruth/{k}/rr" for k in summary} <= set(flat)
    for kind in summary:
        assert flat[f"eval/groundtruth/{kind}/rr"] == summary[kind]["hybrid"]["rr"] > 0
    bad = evaluate_cli(
        f"ckpt_path={tiny_run['ckpt']}",
        "settings=[blend]",
        f"hydra.run.dir={tmp_path / 'bad'}",
        timeout=300,
    )
    assert bad.returncode == 2 and "unknown setting 'blend'" in bad.stderr


def test_a_second_evaluation_into_a_busy_folder_stops_at_once(tiny_run, tmp_path):
    """``evaluate`` holds its out_dir's lock as ``blend`` does: a second one into a folder
    another evaluation is writing is refused in one line, exit 2, nothing written."""
    from nmb_lightning.utils.fs import folder_lock

    busy = tmp_path / "busy"
    with folder_lock(busy):
        res = evaluate_cli(
            f"ckpt_path={tiny_run['ckpt']}",
            "steps=2",
            "settings=[in_skel]",
            "methods=[nla_euler]",
            "pairs.limit=1",
            f"hydra.run.dir={busy}",
        )
    assert res.returncode == 2, res.stderr[-1500:]
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "another process is writing this folder" in lines[0], res.stderr
    assert not (busy / "metrics.json").exists()


def test_anytop_baseline_and_probes(tiny_run, tiny_anytop, tmp_path):
    out = tmp_path / "eval"
    res = evaluate_cli(
        f"ckpt_path={tiny_run['ckpt']}",
        f"anytop_ckpt={tiny_anytop}",
        "settings=[in_skel]",
        "methods=[ours_ddim,anytop]",
        "steps=2",
        "metric_source=features",
        "pairs.n_per_skel=1",
        "pairs.limit=2",
        "groundtruth=false",
        f"hydra.run.dir={out}",
    )
    assert res.returncode == 0, res.stderr[-3000:]
    rec = json.loads((out / "metrics.json").read_text())
    assert [r["method"] for r in rec["results"]] == ["ours_ddim", "anytop"]
    p = rec["probes"]
    for task in ("group", "action"):
        assert 0 <= p[task]["k5"] <= 1 and 0 < p[task]["chance"] <= 1
    assert p["group"]["classes"] == 5
    assert (out / "latent_tsne.png").stat().st_size > 5000


def test_a_fixed_fid_encoder_changes_fid_only(tiny_model):
    """fid_ckpt: every method is scored in one encoder's space; the other metrics do not
    depend on it."""
    import torch

    from nmb_lightning.blending import make_engine
    from nmb_lightning.blending.engine import BlendEngine
    from nmb_lightning.evaluation import evaluate_pairs
    from nmb_lightning.model import build_model

    cache = tiny_model.open_cache(required=True)
    torch.manual_seed(123)
    other = BlendEngine(build_model(**tiny_model.config.net))
    pairs = [("Wolf/Wolf___Walk_0", "Wolf/Wolf___Run_0")]
    own = evaluate_pairs(
        Evaluator(make_engine(tiny_model), cache, EvalConfig(steps=2)),
        "in_skel",
        "nla_euler",
        pairs,
    )["metrics"]
    fixed = evaluate_pairs(
        Evaluator(make_engine(tiny_model), cache, EvalConfig(steps=2), fid_engine=other),
        "in_skel",
        "nla_euler",
        pairs,
    )["metrics"]
    for key in ("proximity", "jerk_ratio", "intra_div_diff"):
        assert fixed[key]["mean"] == own[key]["mean"], key
    assert abs(fixed["fid"]["mean"] - own["fid"]["mean"]) > 1e-6
    # the evaluated model's own-encoder FID is kept beside the common one, and is the same
    # figure an own-encoder evaluation gives
    assert "fid_own" not in own
    assert fixed["fid_own"]["mean"] == pytest.approx(own["fid"]["mean"], rel=1e-9)


def test_committed_evaluation_tables_rebuild_from_their_records():
    """Every committed evaluation run's metrics.md, all its tables, is what its metrics.json
    renders to (``python -m nmb_lightning.report --evaluation <run>``)."""
    from nmb_lightning.evaluation.runner import render

    runs = sorted(  # every committed evaluation record (sweep job records live under runs/)
        p for p in (REPO / "reports").glob("**/metrics.json") if "runs" not in p.parts
    )
    assert runs, "no committed evaluation records"
    for path in runs:
        rec = json.loads(path.read_text())
        assert rec["git"] and "+dirty" not in rec["git"], path
        assert render(rec) + "\n" == (path.parent / "metrics.md").read_text(), path


def test_an_evaluation_record_names_the_code_it_started_on(
    tiny_model, tiny_run, monkeypatch, tmp_path
):
    """A commit made while an evaluation runs must not be what its record claims ran: the
    record's ``git`` is read when the evaluation starts."""
    import nmb_lightning.evaluation as evaluation
    from nmb_lightning.evaluation import runner
    from nmb_lightning.utils import runs

    head = {"now": "started-on"}
    monkeypatch.setattr(runs, "code_version", lambda: head["now"])
    real = evaluation.evaluate_pairs

    def evaluate_pairs(*args, **kwargs):  # a commit lands while the pairs are scored
        head["now"] = "ended-on"
        return real(*args, **kwargs)

    monkeypatch.setattr(evaluation, "evaluate_pairs", evaluate_pairs)  # what runner imports
    cfg = runner.evaluation_config(
        {
            "settings": ["in_skel"],
            "methods": ["nla_euler"],
            "steps": 2,
            "probes": False,
            "groundtruth": False,
            "pairs": {"n_per_skel": 1, "limit": 1},
        },
        paths={
            "data_dir": str(tiny_run["data_dir"]),
            "log_dir": str(tmp_path),
            "output_dir": str(tmp_path),
        },
        ckpt_path=str(tiny_run["ckpt"]),
        out_dir=str(tmp_path / "eval"),
    )
    record = runner.evaluate_model(tiny_model, cfg)
    assert record["git"] == "started-on"
    assert json.loads((tmp_path / "eval" / "metrics.json").read_text())["git"] == "started-on"
