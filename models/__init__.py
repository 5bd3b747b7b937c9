"""Grounding models (zero-shot, MATCH, LaGOR) on frozen 512-d features, as the grounder node uses them."""

from .checkpoint import CheckpointError
from .grounding import DEFAULT_CHECKPOINT, Decision, GroundingModel, load_grounding_model

__all__ = ["DEFAULT_CHECKPOINT", "CheckpointError", "Decision", "GroundingModel", "load_grounding_model"]
