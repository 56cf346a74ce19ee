"""Test-only: run an entry point with a SIGKILL planted at one moment, to prove that an
interrupted run loses nothing and resumes exactly. Production code carries no such hooks.

``python -m tests.kill step 5 nmb_lightning.train ...``: killed after training step 5;
``save 4``: inside the 4th checkpoint save (written, not yet renamed into place);
``writes 3``: after the 3rd clip written by preprocessing (in-process, ``workers=1``).
"""

from __future__ import annotations

import os
import runpy
import signal
import sys


def _die() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def install(moment: str, n: int) -> None:
    if moment == "step":
        from nmb_lightning.lit.module import NMBLitModule

        def on_train_batch_end(self, outputs, batch, batch_idx):
            if self.global_step == n:
                _die()

        NMBLitModule.on_train_batch_end = on_train_batch_end
    elif moment == "save":
        import io

        import torch

        from nmb_lightning.lit import checkpoint_io
        from nmb_lightning.utils import fs

        saves = [0]

        def atomic_torch_save(obj, path):  # the real atomic write; dies on the n-th before rename
            saves[0] += 1
            if saves[0] < n:
                return fs.atomic_torch_save(obj, path)
            buf = io.BytesIO()
            torch.save(obj, buf)
            with fs.atomic_path(path) as tmp:
                tmp.write_bytes(buf.getbuffer())
                _die()

        checkpoint_io.atomic_torch_save = atomic_torch_save
    elif moment == "writes":
        from nmb_lightning.data import preprocess

        real, count = preprocess.save_npy, [0]

        def save_npy(path, array):
            real(path, array)
            count[0] += 1
            if count[0] >= n:
                _die()

        preprocess.save_npy = save_npy
    else:
        raise SystemExit(f"unknown moment {moment!r} (step, save, writes)")


def main() -> None:
    moment, n, module, *args = sys.argv[1:]
    install(moment, int(n))
    sys.argv = [module, *args]
    runpy.run_module(module, run_name="__main__", alter_sys=True)


if __name__ == "__main__":
    main()
