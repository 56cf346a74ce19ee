"""Sweep reports: ``python -m nmb_lightning.report <sweep_dir> --name NAME``."""

from .collect import Job, ReportError, Sweep, load_sweep

__all__ = ["Job", "ReportError", "Sweep", "build", "load_sweep"]


def build(*args, **kwargs):
    """See nmb_lightning.report.__main__.build."""
    from .__main__ import build as _build

    return _build(*args, **kwargs)
