"""Batched blends (``BlendEngine.blend_many``) give each job what it gets alone, and the
evaluation protocol's batched pairs give the one-at-a-time metrics."""

from __future__ import annotations

import numpy as np
import pytest

from nmb_lightning.blending import make_engine
from nmb_lightning.blending.engine import BlendError, BlendJob, InversionCache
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


def test_an_inversion_cache_inverts_each_clip_once_and_changes_nothing(tiny_model):
    """Three pairs over three clips: three inversions instead of six (a clip met twice in one
    batch is inverted once, a clip of an earlier blend is taken from the cache), and every
    blend is the uncached engine's."""
    names = ("Wolf/Wolf___Walk_0", "Wolf/Wolf___Run_0", "Wolf/Wolf___Idle_0")
    a, b, c = (_subject(tiny_model, n) for n in names)
    plain, cached = make_engine(tiny_model), make_engine(tiny_model)
    cached.inversions = InversionCache()
    inverted = []
    invert = cached.invert
    cached.invert = lambda batch, z, sched, states=None: (
        inverted.append(len(batch)) or invert(batch, z, sched, states)
    )
    first = [BlendJob(a, b, overlap=20, seed=1), BlendJob(b, c, overlap=20, seed=2)]
    later = [BlendJob(a, c, overlap=20, seed=3)]
    got = cached.blend_many(first, steps=4) + cached.blend_many(later, steps=4)
    assert sum(inverted) == 3 and len(cached.inversions) == 3
    assert cached.inversions.hits == 2  # a and c in the later call (b twice: one inversion)
    for job, res in zip(first + later, got, strict=True):
        want = plain.blend_many([job], steps=4)[0]
        np.testing.assert_allclose(res.features, want.features, atol=2e-4, rtol=1e-4)
    # another schedule is another inversion
    cached.blend_many([BlendJob(a, b, overlap=20)], steps=3)
    assert len(cached.inversions) == 5


def test_the_inversion_cache_is_bounded_in_bytes_as_well_as_entries():
    """Entries of whole trajectories are large: the oldest go once the bytes pass the bound,
    the newest always stays, and the byte count follows what is held."""
    import torch

    cache = InversionCache(size=10, max_mb=1.0)  # 1 MiB: two 0.4 MiB entries, not three
    for k in range(5):
        cache.put(f"k{k}", torch.zeros(100, 1024))  # 400 KiB of float32
        assert cache.bytes == sum(t.numel() * 4 for t in cache._store.values())
    assert list(cache._store) == ["k3", "k4"] and cache.bytes == 2 * 409600
    cache.put("k4", torch.zeros(10, 10))  # replacing an entry counts only the new one
    assert cache.bytes == 409600 + 400
    huge = InversionCache(max_mb=0.1)
    huge.put("big", torch.zeros(1000, 1000))  # larger than the bound on its own: kept alone
    assert len(huge) == 1
    assert len(InversionCache(size=2, max_mb=100.0)._store) == 0
    small = InversionCache(size=2, max_mb=100.0)
    for k in range(4):
        small.put(f"k{k}", torch.zeros(2))
    assert list(small._store) == ["k2", "k3"]


def test_evaluation_in_batches_gives_the_one_at_a_time_metrics(tiny_model):
    cache = tiny_model.open_cache(required=True)
    pairs = [
        ("Wolf/Wolf___Walk_0", "Wolf/Wolf___Run_0"),
        ("Pony/Pony___Walk_0", "Pony/Pony___Run_0"),
        ("Raven/Raven___Walk_0", "Raven/Raven___Run_0"),
    ]
    out = {}
    for bs, reuse in ((1, False), (1, True), (2, True)):
        cfg = EvalConfig(steps=3, batch_size=bs, reuse_inversions=reuse)
        ev = Evaluator(make_engine(tiny_model), cache, cfg)
        out[bs, reuse] = evaluate_pairs(ev, "in_skel", "ours_ddim", pairs)
        assert (ev.engine.inversions is not None) == reuse
    base = out[1, False]
    for got in out.values():
        assert got["pairs"] == 3
        for key, m in base["metrics"].items():
            for stat in ("mean", "std"):
                want = pytest.approx(m[stat], rel=1e-3, abs=1e-4)
                assert got["metrics"][key][stat] == want, (key, stat)
    with pytest.raises(ValueError, match="batch_size"):
        EvalConfig(batch_size=0)
