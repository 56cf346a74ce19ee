"""nmb-lightning: Neural Motion Blending across arbitrary character topologies."""

__version__ = "0.1.0"
