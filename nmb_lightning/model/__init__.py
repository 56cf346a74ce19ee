"""Networks: enrichment, topology-aware STT layers, semantic encoder, stochastic decoder."""

from .networks import (
    ABLATION_SLOTS,
    MotionAutoencoder,
    SemanticEncoder,
    StochasticDecoder,
    ablation_slots,
    build_model,
)

__all__ = [
    "ABLATION_SLOTS",
    "MotionAutoencoder",
    "SemanticEncoder",
    "StochasticDecoder",
    "ablation_slots",
    "build_model",
]
