"""Stick-figure animations of any topology (bones from ``parents``)."""

from .stick import Panel, render_frames, save_animation

__all__ = ["Panel", "render_frames", "save_animation"]
