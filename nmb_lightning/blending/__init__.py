"""Blending, cross-skeleton blending and retargeting with a trained model (spec E)."""

from .checkpoint import CheckpointError, LoadedModel, load_checkpoint
from .engine import BlendEngine, BlendError, BlendResult, infer_mode
from .export import features_to_motion, write_outputs
from .noise import slerp
from .pipeline import BlendOutputs, blend_clips, make_engine, summary_lines
from .schedules import Schedule
from .subjects import Subject, SubjectError, load_subject
from .timeline import Timeline

__all__ = [
    "BlendEngine",
    "BlendError",
    "BlendOutputs",
    "BlendResult",
    "CheckpointError",
    "LoadedModel",
    "Schedule",
    "Subject",
    "SubjectError",
    "Timeline",
    "blend_clips",
    "features_to_motion",
    "infer_mode",
    "load_checkpoint",
    "load_subject",
    "make_engine",
    "slerp",
    "summary_lines",
    "write_outputs",
]
