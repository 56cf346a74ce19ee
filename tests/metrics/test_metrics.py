"""Golden values of the metrics on constructed inputs, and DDP gathering = one process."""

from __future__ import annotations

import itertools
import socket

import numpy as np
import pytest
import torch

from nmb_lightning.metrics import (
    FID,
    IntraDivDiff,
    JerkRatio,
    Proximity,
    fid,
    flatten_positions,
    gt_intra_div,
    intra_div,
    jerk,
    patched_nn,
)
from nmb_lightning.metrics.functional import frame_costs


def test_fid_closed_forms():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(400, 8))
    assert abs(fid(a, a)) < 1e-6
    mu = rng.normal(size=8)
    assert fid(a, a + mu) == pytest.approx(mu @ mu, rel=1e-6)  # same covariance, shifted mean
    s = 2.0  # scaled set: |(1-s) m|^2 + (1-s)^2 tr Σ
    m, cov = a.mean(0), np.cov(a, rowvar=False)
    assert fid(a, s * a) == pytest.approx((1 - s) ** 2 * (m @ m + np.trace(cov)), rel=1e-6)
    assert np.isnan(fid(a[:1], a))


def _naive_pnn(q, d, tmin):
    c = frame_costs(q, d)
    n_q, n_d = c.shape

    def seg(l_, i, k):
        return sum(c[m, k + m - l_] for m in range(l_, i))

    g = [0.0] + [np.inf] * n_q
    for i in range(1, n_q + 1):
        for l_ in range(0, i - tmin + 1):
            for k in range(0, n_d - (i - l_) + 1):
                g[i] = min(g[i], g[l_] + seg(l_, i, k))
    return g[n_q] / n_q


@pytest.mark.parametrize("n_q,n_d,tmin", [(12, 9, 4), (10, 20, 5), (30, 40, 15)])
def test_patched_nn_matches_the_naive_dynamic_programme(n_q, n_d, tmin):
    rng = np.random.default_rng(n_q + n_d)
    q, d = rng.normal(size=(n_q, 12)), rng.normal(size=(n_d, 12))
    assert patched_nn(q, d, tmin) == pytest.approx(_naive_pnn(q, d, tmin), rel=1e-9)


def test_proximity_of_a_clip_in_its_pool_is_zero():
    rng = np.random.default_rng(1)
    clip = np.cumsum(rng.normal(size=(80, 15)), 0)
    m = Proximity()
    m.update(clip[20:50], [rng.normal(size=(60, 15)), clip])
    assert float(m.compute()["mean"]) == pytest.approx(0.0, abs=1e-12)
    m2 = Proximity()
    m2.update(clip[20:50], [clip[:10]])  # too short to match a 15-frame segment
    assert m2.compute()["n"] == 0


def test_jerk_of_a_cubic_is_exact():
    t = np.arange(20.0)[:, None]
    a = np.array([[0.5, -1.0, 2.0]])
    x = a * t**3 + 3 * t**2 - t
    assert jerk(x) == pytest.approx(6 * np.linalg.norm(a), rel=1e-12)
    assert np.isnan(jerk(x[:3]))
    m = JerkRatio()
    m.update(x, gt_pool_jerk=jerk(x))
    assert float(m.compute()["mean"]) == pytest.approx(1.0)


def test_intra_div_diff_against_own_statistics_is_zero():
    rng = np.random.default_rng(2)
    clip = np.cumsum(rng.normal(size=(90, 9)), 0)
    gt = gt_intra_div([clip], np.random.default_rng(5))
    assert gt == pytest.approx(intra_div(clip, np.random.default_rng(5)))
    m = IntraDivDiff()
    m.update(clip, gt, seed=5)
    assert float(m.compute()["mean"]) == pytest.approx(0.0, abs=1e-12)
    assert np.isnan(intra_div(clip[:20], rng))


def test_flatten_positions_sorts_by_name_and_drops_the_root():
    pos = np.arange(2 * 3 * 3, dtype=float).reshape(2, 3, 3)
    out = flatten_positions(pos, ["root", "b", "a"])
    assert out.shape == (2, 6)
    np.testing.assert_allclose(out[:, :3], pos[:, 2] - pos[:, 0])  # "a" first


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _samples():
    rng = np.random.default_rng(3)
    pool = [np.cumsum(rng.normal(size=(50, 6)), 0) for _ in range(3)]
    return [
        (np.cumsum(rng.normal(size=(30, 6)), 0), rng.normal(size=(30, 4)), rng.normal(size=(60, 4)))
        for _ in range(6)
    ], pool


def _run(metrics, items, pool):
    for k, (trans, gen, ref) in items:
        metrics["fid"].update(gen, ref)
        metrics["prox"].update(trans, pool)
        metrics["jerk"].update(trans, 2.0)
        metrics["div"].update(trans, 1.0, seed=k)
    return {n: {k: float(v) for k, v in m.compute().items()} for n, m in metrics.items()}


def _metrics():
    return {"fid": FID(), "prox": Proximity(), "jerk": JerkRatio(), "div": IntraDivDiff()}


def _worker(rank, port, out):
    import torch.distributed as dist

    dist.init_process_group("gloo", init_method=f"tcp://127.0.0.1:{port}", rank=rank, world_size=2)
    samples, pool = _samples()
    mine = [(k, s) for k, s in enumerate(samples) if k % 2 == rank]
    res = _run(_metrics(), mine, pool)
    if rank == 0:
        torch.save(res, out)
    dist.destroy_process_group()


@pytest.mark.slow
def test_ddp_two_processes_match_one(tmp_path):
    samples, pool = _samples()
    single = _run(_metrics(), list(enumerate(samples)), pool)
    out = tmp_path / "ddp.pt"
    torch.multiprocessing.spawn(_worker, args=(_free_port(), str(out)), nprocs=2, join=True)
    ddp = torch.load(out)
    for name, key in itertools.product(single, ("mean", "std", "n")):
        assert ddp[name][key] == pytest.approx(single[name][key], rel=1e-9), (name, key)
