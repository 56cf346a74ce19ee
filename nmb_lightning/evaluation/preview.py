"""Watching a run get smooth: after each validation, one fixed pair's blend as a strip of
stills across its transition, into ``<run>/previews/`` and, with ``logger=wandb``, wandb's
media panel (issue 26).

The pair is the cache's first in-skeleton walk→run pair (``pair=`` names another), blended
with the run's network as it stands, in eval mode, with a fixed seed: the strips differ only
by what the model learned.
"""

from __future__ import annotations

from pathlib import Path

import lightning as L
import numpy as np
import torch

from ..blending.engine import BlendEngine
from ..blending.subjects import cached_subject
from ..motion import positions_from_features
from ..utils.fs import atomic_path
from ..viz.stick import transition_stills
from .pairs import make_pairs


class BlendPreview(L.Callback):
    """``steps`` DDIM steps of one blend per validation (a few seconds on a CPU at the
    recipe's size); ``every`` > 1 previews every n-th validation only."""

    def __init__(
        self,
        dirpath: str | Path = "previews",
        pair: list[str] | None = None,
        steps: int = 10,
        overlap: int = 20,
        frames: int = 8,
        size: int = 160,
        every: int = 1,
        invert_from: int = 0,
        keep_input: bool = False,
        from_crossfade: float = 0.0,
    ):
        self.dirpath = Path(dirpath)
        self.pair, self.steps, self.overlap = pair, steps, overlap
        self.frames, self.size, self.every = frames, size, max(int(every), 1)
        self.invert_from, self.keep_input = invert_from, keep_input
        self.from_crossfade = from_crossfade
        self._count = 0
        self.written: list[Path] = []

    def on_validation_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if trainer.sanity_checking or not trainer.is_global_zero:
            return
        self._count += 1
        if (self._count - 1) % self.every:
            return
        cache = getattr(trainer.datamodule, "cache", None) if trainer.datamodule else None
        if cache is None:
            return
        if self.pair is None:  # chosen once: every validation previews the same pair
            self.pair = next(iter(make_pairs(cache, "in_skel", "walk_run", n_per_skel=1)), None)
        pair = self.pair
        if pair is None:
            return
        path = self.dirpath / f"step{trainer.global_step:07d}.png"
        self.written.append(self.render(pl_module, cache, pair, path))
        for logger in trainer.loggers:
            if hasattr(logger, "log_image"):  # WandbLogger: the media panel
                logger.log_image("val/blend_preview", [str(path)], step=trainer.global_step)

    @torch.no_grad()
    def render(self, pl_module: L.LightningModule, cache, pair, path: Path) -> Path:
        from PIL import Image, ImageDraw

        dm = pl_module.trainer.datamodule
        engine = BlendEngine(
            pl_module.net,
            diffusion_steps=pl_module.noise_schedule.num_steps,
            temporal_window=dm.hparams.temporal_window,
            tpose_row=dm.hparams.tpose_row,
            max_joints=dm.hparams.max_joints,
            device=pl_module.device,
            invert_from=self.invert_from,
            keep_input=self.keep_input,
            from_crossfade=self.from_crossfade,
        )
        was_training = pl_module.net.training
        try:
            subs = [cached_subject(cache, *spec.split("/", 1), source=spec) for spec in pair]
            res = engine.blend(*subs, overlap=self.overlap, steps=self.steps, seed=0)
        finally:
            pl_module.net.train(was_training)
        pos = positions_from_features(res.features[0])
        parents = np.asarray(subs[0].character.parents)
        stills, picks = transition_stills(
            pos, parents, res.timeline.transition, self.frames, self.size
        )
        pad = 18
        img = Image.new("RGB", (len(stills) * self.size, self.size + pad), (255, 255, 255))
        step = pl_module.trainer.global_step
        ImageDraw.Draw(img).text(
            (4, 2),
            f"step {step}: {pair[0]} -> {pair[1]}, {self.steps} DDIM steps, frames "
            + ", ".join(map(str, picks)),
            fill=(0, 0, 0),
        )
        for c, still in enumerate(stills):
            img.paste(still, (c * self.size, pad))
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp:
            img.save(tmp, format="PNG")
        return path


__all__ = ["BlendPreview"]
