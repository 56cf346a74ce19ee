"""``python -m nmb_lightning.preprocess raw_dir=... out_dir=...``: build a dataset cache.

See ``conf/preprocess.yaml`` for the options and ``nmb_lightning.data.preprocess`` for the work.
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig

from .common import CONFIG_DIR, run_user_task


def run(cfg: DictConfig) -> int:
    from ..data.anytop import import_anytop, is_anytop_dir
    from ..data.preprocess import preprocess
    from ..zoo import ensure_zoo

    raw = Path(str(cfg.raw_dir)).expanduser()
    if str(cfg.raw_dir) == "zoo":
        raw = ensure_zoo(Path(str(cfg.paths.data_dir)).expanduser(), int(cfg.zoo_seed))
    common = dict(embedder=cfg.embedder, overwrite=cfg.overwrite)
    if is_anytop_dir(raw):
        summary = import_anytop(raw, cfg.out_dir, subset=cfg.subset, **common)
    else:
        summary = preprocess(
            raw,
            cfg.out_dir,
            workers=int(cfg.workers),
            strict=bool(cfg.strict),
            subset=cfg.subset,
            character=cfg.character,
            face_joints=list(cfg.face_joints) if cfg.face_joints else None,
            keep_bvh=bool(cfg.keep_bvh),
            progress=bool(cfg.progress),
            **common,
        )
    print("\n".join(summary.lines()))
    if not any(r.status in ("done", "up to date") for r in summary.results):
        from ..data.preprocess import PreprocessError

        first = next(((p, why) for r in summary.results for p, why in r.skipped), None)
        detail = f"; first: {first[0]}: {first[1]}" if first else ""
        raise PreprocessError(
            f"{raw}: no usable clip in any character ({len(summary.results)} tried{detail})"
        )
    return 0


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="preprocess")
def main(cfg: DictConfig) -> None:
    code = run_user_task(lambda: run(cfg), debug=bool(cfg.get("debug")))
    if code:
        sys.exit(code)


if __name__ == "__main__":
    main()
