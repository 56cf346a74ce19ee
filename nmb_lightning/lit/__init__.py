"""Lightning glue: the training module and callbacks."""

from .module import NMBLitModule, batch_condition

__all__ = ["NMBLitModule", "batch_condition"]
