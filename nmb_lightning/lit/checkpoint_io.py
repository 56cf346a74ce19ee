"""Checkpoints written atomically: a process killed while saving leaves the previous file."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch
from lightning.pytorch.plugins.io import TorchCheckpointIO

from ..utils.fs import atomic_path

KILL_IN_SAVE = "NMB_DEBUG_KILL_IN_SAVE"  # test hook: SIGKILL inside the N-th save


class AtomicCheckpointIO(TorchCheckpointIO):
    """``torch.save`` into a temporary file beside the target, fsync, then rename."""

    saves = 0

    def save_checkpoint(self, checkpoint: dict[str, Any], path: str | os.PathLike,
                        storage_options: Any | None = None) -> None:
        with atomic_path(Path(path)) as tmp:
            torch.save(checkpoint, tmp)
            AtomicCheckpointIO.saves += 1
            if int(os.environ.get(KILL_IN_SAVE, "0") or 0) == AtomicCheckpointIO.saves:
                import signal

                os.kill(os.getpid(), signal.SIGKILL)  # written, not yet renamed
