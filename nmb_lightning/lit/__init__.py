"""Lightning glue: the training module and callbacks."""

from .module import NMBLitModule

__all__ = ["NMBLitModule"]
