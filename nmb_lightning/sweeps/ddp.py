"""Lightning DDP inside a Hydra multirun job.

Lightning starts DDP ranks > 0 by re-running the command line. Under ``-m`` that command line
is the whole sweep, so each rank would start a sweep of its own in Hydra's unused run directory.
Here the child command is this job alone: its own overrides, its own output directory (one
directory per job, not per rank), no ``.hydra`` rewrite. Cluster launches (SLURM, torchrun)
start the ranks themselves and never reach this code.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager


def _job_subprocess_cmd(local_rank: int) -> tuple[Sequence[str], str]:
    from hydra.core.hydra_config import HydraConfig
    from hydra.utils import get_original_cwd, to_absolute_path

    import __main__

    hc = HydraConfig.get()
    if __main__.__spec__ is None:
        command = [sys.executable, to_absolute_path(sys.argv[0])]
    else:
        command = [sys.executable, "-m", __main__.__spec__.name]
    command += list(hc.overrides.task)
    command += [
        f'hydra.run.dir="{hc.runtime.output_dir}"',
        f"hydra.job.name={hc.job.name}_ddp_rank_{local_rank}",
        "hydra.output_subdir=null",
    ]
    return command, get_original_cwd()


def patch_lightning_for_multirun() -> None:
    """Make Lightning's subprocess launcher start ranks of this job, not of the sweep."""
    from lightning.fabric.strategies.launchers import subprocess_script as fabric_launcher
    from lightning.pytorch.strategies.launchers import subprocess_script as pl_launcher

    for module in (fabric_launcher, pl_launcher):  # the trainer's module imported it by name
        module._hydra_subprocess_cmd = _job_subprocess_cmd


@contextmanager
def isolated_job() -> Iterator[None]:
    """Leave no DDP state behind for the next job of the same sweep process: Lightning's launcher
    exports LOCAL_RANK, WORLD_SIZE, MASTER_PORT, ... which would make the next job believe it was
    started by an external launcher, and the process group would still be open."""
    saved = dict(os.environ)
    try:
        yield
    finally:
        import torch.distributed as dist

        if dist.is_available() and dist.is_initialized():
            dist.destroy_process_group()
        os.environ.clear()
        os.environ.update(saved)
