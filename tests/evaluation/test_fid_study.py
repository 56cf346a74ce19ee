"""The FID study (issue 29): each candidate's FID split into its terms, on the tiny model."""

from __future__ import annotations

import json

import numpy as np
import pytest

from nmb_lightning.blending import make_engine
from nmb_lightning.evaluation import EvalConfig, Evaluator
from nmb_lightning.evaluation.fid_study import REAL, fid_study, fid_terms, table
from nmb_lightning.evaluation.groundtruth import ground_truth_index
from nmb_lightning.metrics import fid


def test_fid_terms_split_fid_into_its_mean_term():
    rng = np.random.default_rng(0)
    ref = rng.normal(size=(60, 4))
    gen = ref[:20] + 0.5
    t = fid_terms(gen, ref)
    assert t["fid"] == pytest.approx(fid(gen, ref))
    diff = gen.mean(0) - ref.mean(0)
    assert t["mean_term"] == pytest.approx(float(diff @ diff))
    same = fid_terms(ref, ref)  # a set against itself: both terms vanish
    assert abs(same["fid"]) < 1e-6 and same["mean_term"] == 0.0


def test_the_study_scores_real_frames_beside_the_methods(tiny_model):
    cache = tiny_model.open_cache(required=True)
    ev = Evaluator(make_engine(tiny_model), cache, EvalConfig(steps=2))
    pairs = [("Wolf/Wolf___Walk_0", "Wolf/Wolf___Run_0")]
    study = fid_study(ev, pairs, realism_seeds=(1,))
    (row,) = study["pairs"]["rows"]
    assert set(row["scores"]) == {"ours_ddim", "nla_euler", "gt", *REAL[:2]}
    # target_opening is the reference set's own first frames: its mean term by hand
    ref, tgt = ev.subject(pairs[0][0]), ev.subject(pairs[0][1])
    refs = ev.run("in_skel", "gt", ref, tgt, seed=0)["ref_codes"]
    diff = refs[:30].mean(0) - refs.mean(0)
    assert row["scores"]["target_opening"]["mean_term"] == pytest.approx(float(diff @ diff))
    for c, v in row["scores"].items():
        assert np.isfinite(v["fid"]) and 0 <= v["mean_term"] <= v["fid"] + 1e-6, c
    # the zoo: one row per ground-truth blend of the evaluation's overlap, with its truth
    index = json.loads(ground_truth_index(cache).read_text())
    blends = [e for e in index["entries"] if e["kind"] == "blend" and e["overlap"] == 30]
    zoo = study["zoo_ground_truth"]
    assert len(zoo["rows"]) == len(blends) > 0
    assert all("real_transition" in r["scores"] for r in zoo["rows"])
    for block in ("pairs", "zoo_ground_truth"):
        summ = study[block]["summary"]
        assert sum(v["first"] for v in summ.values()) == len(study[block]["rows"])
        assert all(v["n"] == len(study[block]["rows"]) for v in summ.values())
    # realism beside FID on the zoo, against other seeds' takes and against the own clips:
    # the methods' and the real transition's, each ranked within its row
    scored = {"ours_ddim", "nla_euler", "gt", "real_transition"}
    for r in zoo["rows"]:
        have = {c for c, v in r["scores"].items() if "realism" in v}
        assert have == scored and all(r["scores"][c]["realism_clips"] >= 0 for c in have)
        # the hard cut's seam moves as no real motion does; the real transition is real
        assert r["scores"]["real_transition"]["realism"] < r["scores"]["gt"]["realism"], r
    assert study["realism"]["reference_seeds"] == [1]
    summ = zoo["summary"]
    assert sum(summ[c]["realism_first"] for c in scored) == len(zoo["rows"])
    assert sum(summ[c]["realism_rank"] for c in scored) == pytest.approx(1 + 2 + 3 + 4)
    text = table(study)
    assert text.count("| real: ") == 2 + 3 + 1  # two real rows per pair block, three on the
    # zoo, and the zoo's real transition in the realism table
