"""Latent probes (spec F.9): how well the mean semantic code of a clip tells its skeleton
group and its action, by leave-one-out k-NN F1, against the chance baseline."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..blending.engine import BlendEngine
from ..blending.subjects import cached_subject, character_data
from ..data.cache import MotionCache
from .pairs import category

KS = (1, 5, 15, 30)


def clip_descriptors(
    engine: BlendEngine, cache: MotionCache, min_length: int = 20
) -> tuple[np.ndarray, list[str], list[str], list[str]]:
    """Mean per-frame code (N, d) of every clip, with its group, action and name."""
    vecs, groups, actions, names = [], [], [], []
    for name in sorted(cache.characters):
        data = character_data(cache, name)
        for c in cache.clips[name]:
            if c.n_frames < min_length:
                continue
            s = cached_subject(cache, name, c.stem, data=data)
            z = engine.encode(engine.batch([s.sample()]))[0, 1:]
            vecs.append(z.mean(0).double().cpu().numpy())
            groups.append(data.group)
            actions.append(category(Path(c.source).stem))
            names.append(f"{name}/{c.stem}")
    return np.stack(vecs), groups, actions, names


def knn_f1(x: np.ndarray, labels: list[str], ks: tuple[int, ...] = KS) -> dict[str, float]:
    """Leave-one-out k-NN (Euclidean, majority vote) macro F1 per k, and the chance baseline
    max(1/C, majority rate)."""
    from sklearn.metrics import f1_score

    y = np.asarray(labels)
    d = ((x[:, None] - x[None]) ** 2).sum(-1)
    np.fill_diagonal(d, np.inf)
    order = np.argsort(d, axis=1)
    classes, counts = np.unique(y, return_counts=True)
    out = {
        "chance": float(max(1 / len(classes), counts.max() / len(y))),
        "classes": int(len(classes)),
        "n": int(len(y)),
    }
    for k in ks:
        kk = min(k, len(y) - 1)
        pred = np.array([_vote(v) for v in y[order[:, :kk]]])
        out[f"k{k}"] = float(f1_score(y, pred, average="macro"))
    return out


def _vote(neighbours: np.ndarray) -> str:
    """Majority label; a tie goes to the tied label of the nearest neighbour."""
    labs, cnt = np.unique(neighbours, return_counts=True)
    top = set(labs[cnt == cnt.max()])
    return next(lab for lab in neighbours if lab in top)


def tsne_figure(
    x: np.ndarray, groups: list[str], actions: list[str], path: Path, seed: int = 0
) -> Path:
    """Two t-SNE panels of the descriptors, coloured by group and by action."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from sklearn.manifold import TSNE

    emb = TSNE(
        n_components=2,
        perplexity=min(30.0, max(2.0, (len(x) - 1) / 3)),
        random_state=seed,
        init="pca",
    ).fit_transform(x)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
    for ax, labels, title in ((axes[0], groups, "skeleton group"), (axes[1], actions, "action")):
        for lab in sorted(set(labels)):
            sel = np.asarray(labels) == lab
            ax.scatter(emb[sel, 0], emb[sel, 1], s=14, label=lab)
        ax.set_title(f"t-SNE of mean semantic codes: {title}")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)
    return path


def latent_probes(engine: BlendEngine, cache: MotionCache, figure: Path | None = None) -> dict:
    x, groups, actions, _ = clip_descriptors(engine, cache)
    out = {"group": knn_f1(x, groups), "action": knn_f1(x, actions)}
    if figure is not None and len(x) >= 5:
        out["figure"] = str(tsne_figure(x, groups, actions, figure))
    return out
