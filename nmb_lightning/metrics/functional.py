"""The paper's metrics as plain functions on numpy arrays (spec F.3-F.6).

Motions are (T, D) float arrays of root-relative joint positions flattened per frame
(:func:`~nmb_lightning.metrics.inputs.metric_positions`), D = 3 × (joints − 1).
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy import linalg

TMIN = 15


def joint_errors(pos: np.ndarray, truth: np.ndarray) -> dict[str, float]:
    """Mean joint distance over the common frames: ``rr`` with each frame's root x/z removed,
    ``world`` with the trajectories kept."""
    n = min(len(pos), len(truth))
    p, t = pos[:n], truth[:n]
    world = float(np.linalg.norm(p - t, axis=-1).mean())
    pr, tr = p.copy(), t.copy()
    pr[..., [0, 2]] -= pr[:, :1, [0, 2]]
    tr[..., [0, 2]] -= tr[:, :1, [0, 2]]
    return {"rr": float(np.linalg.norm(pr - tr, axis=-1).mean()), "world": world}


def frame_costs(query: np.ndarray, db: np.ndarray) -> np.ndarray:
    """c[i, k] = mean over joints of ‖query_i[j] − db_k[j]‖₂ (the "loc" cost), (L, N).

    torch's ``cdist`` per joint from the coordinate differences (exact: a frame matched to
    itself costs 0), without materialising the (L, N, J, 3) difference array.
    """
    import torch

    q = torch.from_numpy(np.ascontiguousarray(query, dtype=np.float64)).reshape(len(query), -1, 3)
    d = torch.from_numpy(np.ascontiguousarray(db, dtype=np.float64)).reshape(len(db), -1, 3)
    dist = torch.cdist(
        q.transpose(0, 1), d.transpose(0, 1), compute_mode="donot_use_mm_for_euclid_dist"
    )  # (J, L, N)
    return dist.mean(0).numpy()


def patched_nn(
    query: np.ndarray, db: np.ndarray, tmin: int = TMIN, costs: np.ndarray | None = None
) -> float:
    """Patched nearest neighbour (spec F.3): the query cut into contiguous segments of at
    least ``tmin`` frames, each matched to contiguous frames of ``db``, minimising the summed
    frame cost; returned per query frame. ``inf`` when no segmentation fits.

    Segment costs come from prefix sums along the cost matrix's diagonals, so the dynamic
    programme is a loop over query frames of vector operations, not a triple loop.
    """
    n_q, n_d = len(query), len(db)
    if n_q < tmin or n_d < tmin:
        return float("inf")
    c = frame_costs(query, db) if costs is None else costs  # (L, N)
    offsets = np.arange(-(n_q - 1), n_d)  # δ = db start − query start
    cols = np.arange(n_q)[:, None] + offsets[None, :]  # db frame matched to query frame m
    inside = (cols >= 0) & (cols < n_d)
    vals = np.where(inside, c[np.arange(n_q)[:, None], np.clip(cols, 0, n_d - 1)], 0.0)
    prefix = np.concatenate([np.zeros((1, len(offsets))), np.cumsum(vals, 0)])  # (L+1, δ)
    # first/last query frame each diagonal can match: segment [l, i) fits iff l >= lo, i <= hi
    lo = np.maximum(0, -offsets)
    hi = np.minimum(n_q, n_d - offsets)
    best = np.full((n_q + 1, n_q + 1), np.inf)
    for length in range(tmin, n_q + 1):
        l_idx = np.arange(0, n_q - length + 1)
        i_idx = l_idx + length
        seg = prefix[i_idx] - prefix[l_idx]  # (n_l, δ)
        ok = (l_idx[:, None] >= lo[None]) & (i_idx[:, None] <= hi[None])
        best[l_idx, i_idx] = np.where(ok, seg, np.inf).min(1)
    g = np.full(n_q + 1, np.inf)
    g[0] = 0.0
    for i in range(tmin, n_q + 1):
        g[i] = np.min(g[: i - tmin + 1] + best[: i - tmin + 1, i])
    return float(g[n_q] / n_q)


def proximity(query: np.ndarray, pool: list[np.ndarray], tmin: int = TMIN) -> float:
    """min over pool clips of :func:`patched_nn` (``inf`` with no usable clip). The frame
    costs against the whole pool are one computation."""
    clips = [c for c in pool if c.shape[1] == query.shape[1] and len(c) >= tmin]
    if not clips or len(query) < tmin:
        return float("inf")
    costs = frame_costs(query, np.concatenate(clips))
    edges = np.cumsum([0] + [len(c) for c in clips])
    return float(
        min(
            patched_nn(query, c, tmin, costs[:, a:b])
            for c, a, b in zip(clips, edges[:-1], edges[1:], strict=True)
        )
    )


def jerk(x: np.ndarray) -> float:
    """Mean over frames of ‖Δ³x_t‖₂ on the flattened frame vector; NaN under 4 frames."""
    if len(x) < 4:
        return float("nan")
    d3 = np.diff(np.asarray(x, dtype=np.float64), n=3, axis=0)
    return float(np.linalg.norm(d3, axis=-1).mean())


def avg_per_frame_dist(a: np.ndarray, b: np.ndarray) -> float:
    """Mean over frames and joints of ‖a_t[j] − b_t[j]‖₂."""
    d = (a - b).reshape(len(a), -1, 3)
    return float(np.sqrt((d * d).sum(-1)).mean())


def intra_div(
    x: np.ndarray, rng: np.random.Generator, window: int = TMIN, samples: int = 10
) -> float:
    """Mean distance between ``samples`` random pairs of ``window``-frame windows of ``x``
    (starts uniform in [0, len − window)); NaN when the clip is shorter than 2 windows."""
    if len(x) < 2 * window:
        return float("nan")
    starts = rng.integers(0, len(x) - window, size=(samples, 2))
    return float(
        np.mean([avg_per_frame_dist(x[s : s + window], x[t : t + window]) for s, t in starts])
    )


def gt_intra_div(
    clips: list[np.ndarray], rng: np.random.Generator, window: int = TMIN, samples: int = 10
) -> float:
    """:func:`intra_div` averaged over a character's clips longer than 2 windows."""
    vals = [intra_div(c, rng, window, samples) for c in clips if len(c) > 2 * window]
    return float(np.mean(vals)) if vals else float("nan")


def fid(a: np.ndarray, b: np.ndarray, eps: float = 1e-6) -> float:
    """Fréchet distance between Gaussians fitted to two sets of vectors (N, d): unbiased
    covariances, scipy's sqrtm, ε·I added when the square root is not finite; NaN with fewer
    than 2 vectors in a set."""
    if len(a) < 2 or len(b) < 2:
        return float("nan")
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    mu1, mu2 = a.mean(0), b.mean(0)
    s1, s2 = np.atleast_2d(np.cov(a, rowvar=False)), np.atleast_2d(np.cov(b, rowvar=False))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        covmean = linalg.sqrtm(s1 @ s2)
        if not np.isfinite(covmean).all():
            off = np.eye(len(s1)) * eps
            covmean = linalg.sqrtm((s1 + off) @ (s2 + off))
    if np.iscomplexobj(covmean):
        if np.abs(covmean.imag).max() > 1e-3:
            warnings.warn(
                f"FID: imaginary part {np.abs(covmean.imag).max():.2e} dropped", stacklevel=2
            )
        covmean = covmean.real
    diff = mu1 - mu2
    return float(diff @ diff + np.trace(s1) + np.trace(s2) - 2 * np.trace(covmean))


__all__ = [
    "avg_per_frame_dist",
    "fid",
    "frame_costs",
    "gt_intra_div",
    "intra_div",
    "jerk",
    "joint_errors",
    "patched_nn",
    "proximity",
    "realism",
    "realism_of",
    "window_descriptors",
]


def window_descriptors(x: np.ndarray, window: int) -> list[np.ndarray]:
    """Every ``window``-frame window of a (T, D) motion as two flattened blocks: its
    frame-to-frame steps and the steps' changes, (N, ·) each: how the pose moves, whatever
    the pose."""
    x = np.asarray(x, dtype=np.float64)
    n = len(x) - window + 1
    if n < 1:
        raise ValueError(f"a motion of {len(x)} frames has no {window}-frame window")
    win = np.swapaxes(np.lib.stride_tricks.sliding_window_view(x, window, axis=0), 1, 2)
    return [b.reshape(n, -1) for b in (np.diff(win, axis=1), np.diff(win, n=2, axis=1))]


def realism(candidate: np.ndarray, reference: list[np.ndarray], window: int = 8) -> float:
    """Mean distance from each ``window``-frame window of a (T, D) motion to the nearest
    window of the real ``reference`` clips (not in the paper; ``docs/manual/evaluation.md``).

    A window is how its joints move (frame-to-frame steps and their changes), each block
    divided by its RMS over the reference's windows so speed and smoothness weigh alike. It
    asks whether every moment of the motion moves as some moment of real motion does, not
    whether the motion covers the reference (FID's question); 0 for a copy of reference
    frames; the distance is per coordinate, so characters of different joint counts compare.
    Poses are left out: a transition's poses lie between its clips', where no other
    take's poses are, and with them the zoo's real transitions ranked last
    (``reports/evaluation/realism/``).
    """
    return realism_of([candidate], reference, window)[0]


def realism_of(
    candidates: list[np.ndarray], reference: list[np.ndarray], window: int = 8
) -> list[float]:
    """:func:`realism` of each candidate against one reference, whose windows and scales are
    built once."""
    import torch

    ref = [window_descriptors(c, window) for c in reference if len(c) >= window]
    if not ref:
        raise ValueError(f"no reference clip has {window} frames")
    blocks = [np.concatenate([r[i] for r in ref]) for i in range(2)]
    scales = [float(np.sqrt((b**2).mean())) or 1.0 for b in blocks]
    db = torch.from_numpy(np.concatenate([b / s for b, s in zip(blocks, scales, strict=True)], 1))
    out = []
    for candidate in candidates:
        query = window_descriptors(candidate, window)
        q = np.concatenate([b / s for b, s in zip(query, scales, strict=True)], axis=1)
        dist = torch.cdist(torch.from_numpy(q), db).min(dim=1).values
        # per coordinate (RMS over the window's numbers): more joints are not farther
        out.append(float(dist.mean()) / np.sqrt(q.shape[1]))
    return out
