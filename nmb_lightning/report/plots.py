"""The report's PNG figures (matplotlib, headless): training curves, metric bars with error bars,
the k-NN probe plot with its chance line, t-SNE pictures, a strip of blend frames."""

from __future__ import annotations

import shutil
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..evaluation.protocol import STRIP_FILE  # noqa: E402
from .tables import EVAL_METRICS, Group, Table  # noqa: E402

_COLORS = plt.rcParams["axes.prop_cycle"].by_key()["color"]


def _save(fig, path: Path) -> Path:
    from ..utils.fs import atomic_path

    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path


def training_curves(
    groups: list[Group], path: Path, keys: tuple[str, ...] = ("val/loss", "train/loss")
) -> Path | None:
    """One line per job, coloured by group (replicates share a colour)."""
    keys = tuple(k for k in keys if any(j.curve(k) for g in groups for j in g.jobs))
    if not keys:
        return None
    fig, axes = plt.subplots(1, len(keys), figsize=(5.2 * len(keys), 3.6), squeeze=False)
    for ax, key in zip(axes[0], keys, strict=True):
        for gi, g in enumerate(groups):
            for k, j in enumerate(g.jobs):
                pts = j.curve(key)
                if not pts:
                    continue
                s, v = (np.asarray(a, dtype=float) for a in zip(*pts, strict=True))
                color = _COLORS[gi % len(_COLORS)]
                if len(v) > 20:  # noisy per-batch losses: faint raw values, a moving average
                    ax.plot(s, v, color=color, alpha=0.15, lw=0.8)
                    w = max(len(v) // 20, 3)
                    v = np.convolve(v, np.ones(w) / w, mode="valid")
                    s = s[w - 1 :]
                ax.plot(
                    s,
                    v,
                    color=color,
                    alpha=0.9,
                    lw=1.2,
                    ls="--" if j.status == "pruned" else "-",
                    label=g.label if k == 0 else None,
                )
        ax.set_xlabel("step")
        ax.set_ylabel(key)
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    return _save(fig, path)


def metric_bars(table: Table, path: Path) -> Path:
    cols = [c for c in EVAL_METRICS if any(c[0] in cells for _, cells in table.rows)]
    fig, axes = plt.subplots(1, len(cols), figsize=(3.2 * len(cols), 3.3), squeeze=False)
    labels = [g.label for g, _ in table.rows]
    for ax, (name, title, goal) in zip(axes[0], cols, strict=True):
        means = [cells[name].mean if name in cells else np.nan for _, cells in table.rows]
        errs = [(cells[name].err or 0.0) if name in cells else 0.0 for _, cells in table.rows]
        x = np.arange(len(labels))
        ax.bar(x, means, yerr=errs, capsize=4, color=[_COLORS[i % len(_COLORS)] for i in x])
        if goal == "one":
            ax.axhline(1.0, color="k", lw=0.8, ls=":")
        ax.set_xticks(x, labels, rotation=30, ha="right", fontsize=8)
        ax.set_title(title, fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    fig.suptitle(f"{table.setting} / {table.method} ({table.err_kind})", fontsize=9)
    return _save(fig, path)


def probe_plot(rows: list[tuple[str, str, dict]], path: Path) -> Path | None:
    """F1 of the k-NN probes against k, per group; the dotted line is chance."""
    if not rows:
        return None
    tasks = [t for t in ("group", "action") if any(r[1] == t for r in rows)]
    fig, axes = plt.subplots(1, len(tasks), figsize=(4.6 * len(tasks), 3.4), squeeze=False)
    ks = [1, 5, 15, 30]
    labels = list(dict.fromkeys(r[0] for r in rows))
    for ax, task in zip(axes[0], tasks, strict=True):
        chance = None
        for lab, t, r in rows:
            if t != task:
                continue
            c = _COLORS[labels.index(lab) % len(_COLORS)]
            ax.plot(ks, [r[f"k{k}"] for k in ks], marker="o", color=c, label=lab)
            chance = r["chance"]
        if chance is not None:
            ax.axhline(chance, color="k", ls=":", lw=1, label="chance")
        ax.set_xscale("log")
        ax.set_xticks(ks, [str(k) for k in ks])
        ax.set_ylim(0, 1)
        ax.set_xlabel("k (nearest neighbours)")
        ax.set_ylabel("macro F1")
        ax.set_title(f"k-NN probe: {task}", fontsize=10)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    return _save(fig, path)


def copy_tsne(groups: list[Group], folder: Path) -> list[tuple[str, Path]]:
    """The first replicate's latent t-SNE picture of each group."""
    out = []
    for i, g in enumerate(groups):
        for j in g.done:
            src = j.dir / "latent_tsne.png"
            if src.exists():
                dst = folder / f"tsne_{i}.png"
                folder.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(src, dst)
                out.append((g.label, dst))
                break
    return out


def blend_strip(
    groups: list[Group], path: Path, frames: int = 6, size: int = 200
) -> tuple[Path | None, int | None]:
    """One row per group: ``frames`` stills across the transition of the first in-skeleton
    benchmark pair, as that group's first evaluation generated it (its ``blend_strip.npz``;
    the model is not run again). Returns the picture and the evaluation's step count."""
    from PIL import Image, ImageDraw

    from ..viz.stick import transition_stills

    rows, steps = [], None
    for g in groups:
        npz = next((j.dir / STRIP_FILE for j in g.done if (j.dir / STRIP_FILE).exists()), None)
        if npz is None:
            continue
        with np.load(npz) as z:
            pos, parents, (s, e) = z["positions"], z["parents"], z["transition"].tolist()
            ref, tgt = z["pair"].tolist()
            steps = int(z["steps"])
        stills, picks = transition_stills(pos, parents, (s, e), frames, size)
        rows.append((f"{g.label}: {ref} -> {tgt}", stills, picks))
    if not rows:
        return None, None
    pad = 18
    img = Image.new("RGB", (frames * size, len(rows) * (size + pad)), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    for r, (title, stills, picks) in enumerate(rows):
        y = r * (size + pad)
        draw.text((4, y + 2), title + "   frames " + ", ".join(map(str, picks)), fill=(0, 0, 0))
        for c, still in enumerate(stills):
            img.paste(still, (c * size, y + pad))
    from ..utils.fs import atomic_path

    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp_path:
        img.save(tmp_path, format="PNG")
    return path, steps
