"""Checkpoints written atomically: a process killed while saving leaves the previous file."""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Any

import torch
from lightning.pytorch.plugins.io import TorchCheckpointIO

from ..utils.fs import atomic_path


class AtomicCheckpointIO(TorchCheckpointIO):
    """``torch.save`` into a temporary file beside the target, fsync, then rename."""

    def save_checkpoint(
        self,
        checkpoint: dict[str, Any],
        path: str | os.PathLike,
        storage_options: Any | None = None,
    ) -> None:
        # serialised in memory first: torch's zip writer turns a failed write (a full disk)
        # into a RuntimeError, while a plain write raises the OSError that names the problem
        buf = io.BytesIO()
        torch.save(checkpoint, buf)
        with atomic_path(Path(path)) as tmp:
            tmp.write_bytes(buf.getbuffer())
