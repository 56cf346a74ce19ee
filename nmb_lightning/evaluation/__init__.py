"""The paper's evaluation protocol: benchmark pairs, methods and baselines, aggregation."""

from .baselines import crossfade
from .pairs import category, make_pairs, read_pairs, write_pairs
from .protocol import METHODS, SETTINGS, EvalConfig, Evaluator, evaluate_pairs, format_table

__all__ = [
    "METHODS",
    "SETTINGS",
    "EvalConfig",
    "Evaluator",
    "category",
    "crossfade",
    "evaluate_pairs",
    "format_table",
    "make_pairs",
    "read_pairs",
    "write_pairs",
]
