"""``nmb-evaluate ckpt_path=...`` (``python -m nmb_lightning.evaluate``): the paper's tables for
a checkpoint (:mod:`nmb_lightning.evaluation.runner`). Returns the flat metrics
(``eval/<setting>/<method>/<metric>``), so sweeps can optimise them."""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from .common import CONFIG_DIR, run_cli_job, set_threads


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="evaluate")
def main(cfg: DictConfig) -> dict | None:
    """Returns the flat metrics (a multirun job records them in done.json)."""
    from ..evaluation.runner import evaluate, flat_metrics
    from ..utils.fs import folder_lock

    def job() -> dict:
        with folder_lock(cfg.out_dir):  # a second evaluation into this folder stops at once
            return flat_metrics(evaluate(cfg))

    set_threads(cfg.get("threads"))
    return run_cli_job(
        job,
        debug=bool(cfg.get("debug_errors")),
        rerun_done=bool(cfg.get("rerun_done")),
    )


if __name__ == "__main__":
    main()
