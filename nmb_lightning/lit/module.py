"""The LightningModule: x0-predicting diffusion training of the semantic autoencoder (spec D)."""

from __future__ import annotations

from collections.abc import Callable

import lightning as L
import torch

from ..data.collate import MotionBatch
from ..diffusion import NoiseSchedule, diffusion_loss
from ..model import MotionAutoencoder
from ..model.inference_config import InferenceConfig


def _rng_states() -> dict:
    import random

    import numpy as np

    kind, keys, pos, has_gauss, cached = np.random.get_state()
    # plain tensors and numbers, so checkpoints load with torch.load(weights_only=True)
    return {
        "torch": torch.get_rng_state(),
        "numpy": (kind, torch.from_numpy(keys.copy()), pos, has_gauss, cached),
        "python": random.getstate(),
    }


def _set_rng_states(states: dict) -> None:
    import random

    import numpy as np

    torch.set_rng_state(states["torch"])
    kind, keys, pos, has_gauss, cached = states["numpy"]
    np.random.set_state((kind, keys.numpy(), pos, has_gauss, cached))
    random.setstate(states["python"])


class NMBLitModule(L.LightningModule):
    """Trains encoder and decoder jointly: x_t = q(x0, t), z = E(x0), loss(D(x_t, t, z), x0).

    ``optimizer`` / ``scheduler`` are partials (Hydra ``_partial_: true``); the scheduler is
    stepped every iteration (StepLR(10k, 0.99) by default, spec D.4). On a non-finite loss the
    step is skipped (``nan_policy="skip"``) or the run stops (``"stop"``), naming the clips.
    """

    def __init__(
        self,
        net: MotionAutoencoder,
        optimizer: Callable,
        scheduler: Callable | None = None,
        diffusion_steps: int = 100,
        lambda_rot: float = 1.0,
        nan_policy: str = "skip",
        compile: bool = False,
        low_t_fraction: float = 0.0,
        low_t_steps: int = 10,
        lambda_vel: float = 0.0,
    ):
        super().__init__()
        if nan_policy not in ("skip", "stop"):
            raise ValueError(f"nan_policy must be 'skip' or 'stop', got {nan_policy!r}")
        if not 0.0 <= low_t_fraction <= 1.0 or not 1 <= low_t_steps <= diffusion_steps:
            raise ValueError(
                f"low_t_fraction must be in [0, 1] and low_t_steps in [1, {diffusion_steps}], "
                f"got {low_t_fraction} and {low_t_steps}"
            )
        # The optimiser/scheduler factories stay out of the checkpoint's hyperparameters: they
        # are not plain data, and checkpoints must load with torch.load(weights_only=True).
        self.save_hyperparameters(ignore=["net", "optimizer", "scheduler"], logger=False)
        self.optimizer_factory, self.scheduler_factory = optimizer, scheduler
        self.net = torch.compile(net) if compile else net
        self.noise_schedule = NoiseSchedule.cosine(diffusion_steps)
        self.lambda_rot = lambda_rot
        self.lambda_vel = lambda_vel
        # What inference needs to rebuild the network alone (set by train.py), saved in every
        # checkpoint under "nmb" as plain data.
        self.inference_config: InferenceConfig | None = None

    def _timesteps(self, n: int, dev, generator: torch.Generator | None, train: bool):
        """Uniform over [0, T) (the paper); in training, ``low_t_fraction`` of the batch instead
        uniform over the first ``low_t_steps``: the near-identity denoising that DDIM inversion
        divides by sqrt(1 - abar_0) at its first step (reports/recipe_zoo.md)."""
        t = torch.randint(0, self.noise_schedule.num_steps, (n,), device=dev, generator=generator)
        frac = self.hparams.get("low_t_fraction", 0.0)
        if train and frac > 0:
            low = torch.randint(0, self.hparams.low_t_steps, (n,), device=dev, generator=generator)
            pick = torch.rand(n, device=dev, generator=generator) < frac
            t = torch.where(pick, low, t)
        return t

    def losses(
        self, batch: MotionBatch, generator: torch.Generator | None = None, train: bool = True
    ) -> dict[str, torch.Tensor]:
        """The training objective of one batch (``loss`` and its parts): what a training step
        minimises and validation reports (``train=False``: uniform timesteps); public so
        benchmarks and tests time and check the step without a Trainer."""
        x0 = batch.motion
        n = len(batch)
        dev = x0.device
        t = self._timesteps(n, dev, generator, train)
        noise = torch.randn(x0.shape, device=dev, generator=generator, dtype=x0.dtype)
        x_t = self.noise_schedule.q_sample(x0, t, noise)
        cond = batch.condition()
        z = self.net.encode(x0, cond)
        x0_hat = self.net(x_t, t, cond, z)
        return diffusion_loss(
            x0,
            x0_hat,
            batch.mean,
            batch.std,
            batch.frame_mask,
            batch.joint_mask,
            self.lambda_rot,
            lambda_vel=self.lambda_vel,
        )

    def training_step(self, batch: MotionBatch, batch_idx: int):
        losses = self.losses(batch)
        if not torch.isfinite(losses["loss"]):
            msg = f"non-finite loss at step {self.global_step} on clips {', '.join(batch.clips)}"
            if self.hparams.nan_policy == "stop":
                raise FloatingPointError(msg)
            self.print(f"warning: {msg}; step skipped")
            return None
        for k, v in losses.items():
            self.log(f"train/{k}", v, prog_bar=k == "loss", batch_size=len(batch))
        self.log("train/lr", self.optimizers().param_groups[0]["lr"], batch_size=len(batch))
        return losses["loss"]

    def validation_step(self, batch: MotionBatch, batch_idx: int) -> None:
        # Same noise and timesteps at every validation, so the curve measures the model only.
        g = torch.Generator(device=batch.motion.device).manual_seed(1000 + batch_idx)
        losses = self.losses(batch, g, train=False)  # uniform t: comparable across recipes
        for k, v in losses.items():
            self.log(f"val/{k}", v, prog_bar=k == "loss", batch_size=len(batch), sync_dist=True)

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        # The diffusion noise and timesteps come from the global RNG: saving its state makes a
        # resumed run continue exactly as an uninterrupted one would.
        checkpoint["rng_states"] = _rng_states()
        if self.inference_config is not None:
            checkpoint["nmb"] = self.inference_config.to_dict()

    def on_load_checkpoint(self, checkpoint: dict) -> None:
        if "rng_states" in checkpoint:
            _set_rng_states(checkpoint["rng_states"])
        if checkpoint.get("nmb") is not None:
            self.inference_config = InferenceConfig.from_dict(checkpoint["nmb"])

    def configure_optimizers(self):
        opt = self.optimizer_factory(params=self.parameters())
        if self.scheduler_factory is None:
            return opt
        return {
            "optimizer": opt,
            "lr_scheduler": {"scheduler": self.scheduler_factory(opt), "interval": "step"},
        }
