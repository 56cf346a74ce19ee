"""Batched blends (``BlendEngine.blend_many``) give each job what it gets alone, and the
evaluation protocol's batched pairs give the one-at-a-time metrics."""

from __future__ import annotations

import numpy as np
import pytest

from nmb_lightning.blending import make_engine
from nmb_lightning.blending.engine import BlendError, BlendJob
from nmb_lightning.blending.subjects import cached_subject
from nmb_lightning.evaluation import EvalConfig, Evaluator, evaluate_pairs


def _subject(model, spec: str):
    char, stem = spec.split("/", 1)
    return cached_subject(model.open_cache(required=True), char, stem, source=spec)


def test_blend_many_matches_one_at_a_time(tiny_model):
    """Different skeletons, lengths and repetitions in one padded batch: each job's output is
    its lone blend's (masks keep the jobs apart; seeds are per job)."""
    engine = make_engine(tiny_model)
    s = {
        n: _subject(tiny_model, n)
        for n in (
            "Wolf/Wolf___Walk_0",
            "Wolf/Wolf___Run_0",
            "Pony/Pony___Run_0",
            "Raven/Raven___Walk_0",
        )
    }
    jobs = [
        BlendJob(s["Wolf/Wolf___Walk_0"], s["Wolf/Wolf___Run_0"], overlap=20, seed=3),
        BlendJob(
            s["Raven/Raven___Walk_0"],
            s["Pony/Pony___Run_0"],
            overlap=15,
            mode="cross",
            repetitions=2,
            seed=5,
        ),
        BlendJob(s["Pony/Pony___Run_0"], s["Wolf/Wolf___Walk_0"], overlap=25, seed=8),
    ]
    together = engine.blend_many(jobs, steps=4)
    for job, got in zip(jobs, together, strict=True):
        alone = engine.blend(
            job.ref,
            job.tgt,
            overlap=job.overlap,
            mode=job.mode,
            repetitions=job.repetitions,
            seed=job.seed,
            steps=4,
        )
        assert got.features.shape == alone.features.shape
        assert got.timeline == alone.timeline
        np.testing.assert_allclose(got.features, alone.features, atol=2e-4, rtol=1e-4)
        for k in alone.inverted:
            np.testing.assert_allclose(got.inverted[k], alone.inverted[k], atol=2e-4, rtol=1e-4)


def test_batched_ddpm_chains_draw_each_jobs_own_noise(tiny_model):
    engine = make_engine(tiny_model)
    wolf, pony = (
        _subject(tiny_model, "Wolf/Wolf___Run_0"),
        _subject(tiny_model, "Pony/Pony___Run_0"),
    )
    jobs = [
        BlendJob(wolf, pony, mode="retarget", sampler="ddpm", repetitions=2, seed=1),
        BlendJob(pony, wolf, mode="retarget", sampler="ddpm", repetitions=1, seed=2),
    ]
    together = engine.blend_many(jobs, steps=4)
    for job, got in zip(jobs, together, strict=True):
        alone = engine.blend(
            job.ref,
            job.tgt,
            mode="retarget",
            sampler="ddpm",
            repetitions=job.repetitions,
            seed=job.seed,
            steps=4,
        )
        np.testing.assert_allclose(got.features, alone.features, atol=2e-4, rtol=1e-4)
    with pytest.raises(BlendError, match="share the sampler"):
        engine.blend_many([jobs[0], BlendJob(wolf, pony, mode="cross", sampler="ddim")], steps=4)


def test_evaluation_in_batches_gives_the_one_at_a_time_metrics(tiny_model):
    cache = tiny_model.open_cache(required=True)
    pairs = [
        ("Wolf/Wolf___Walk_0", "Wolf/Wolf___Run_0"),
        ("Pony/Pony___Walk_0", "Pony/Pony___Run_0"),
        ("Raven/Raven___Walk_0", "Raven/Raven___Run_0"),
    ]
    out = {}
    for bs in (1, 2):
        ev = Evaluator(make_engine(tiny_model), cache, EvalConfig(steps=3, batch_size=bs))
        out[bs] = evaluate_pairs(ev, "in_skel", "ours_ddim", pairs)
    assert out[1]["pairs"] == out[2]["pairs"] == 3
    for key, m in out[1]["metrics"].items():
        for stat in ("mean", "std"):
            assert out[2]["metrics"][key][stat] == pytest.approx(m[stat], rel=1e-3, abs=1e-4), (
                key,
                stat,
            )
    with pytest.raises(ValueError, match="batch_size"):
        EvalConfig(batch_size=0)
