"""The model the grounder node uses: encoders plus one head, loaded from a self-describing checkpoint."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from snare_ros.constants import NUM_VIEWS

from .checkpoint import CheckpointError, load_module_weights, read_checkpoint
from .encoders import ClipEncoder, Encoder, MiniLMCNNEncoder
from .heads import FUSIONS, HEAD_KINDS, LagorHead, build_head, fused, normalise

DEFAULT_CHECKPOINT = Path(__file__).resolve().parent / "checkpoints" / "default.pt"
NO_VIEW_ESTIMATE = -1


@dataclass(frozen=True)
class Decision:
    """probabilities [M] (softmax over candidates); estimated_views [M, N] (0..7, -1 without estimator)."""

    probabilities: np.ndarray
    estimated_views: np.ndarray

    @property
    def choice(self) -> int:
        return int(np.argmax(self.probabilities))

    @property
    def confidence(self) -> float:
        return float(np.max(self.probabilities))


class GroundingModel:
    """encode_text / encode_images give 512-d features; decide() picks among M candidates seen N times."""

    def __init__(self, encoder: Encoder, head: nn.Module, meta: dict | None = None, fusion: str = "features"):
        self.encoder, self.head, self.meta, self.fusion = encoder, head.eval(), meta or {}, fusion
        self.scorer = fused(self.head, fusion)  # how decide() combines a candidate's views (heads.FUSIONS)

    @property
    def head_kind(self) -> str:
        return self.head.kind

    @property
    def tokenizer(self):
        """The text encoder's tokenizer (CLIP's own, else MiniLM's): which words the model can read."""
        return self.encoder.tokenizer

    def encode_text(self, texts: list[str]) -> np.ndarray:
        """[T, 512]."""
        return self.encoder.encode_text(texts)

    def encode_images(self, crops: list[np.ndarray]) -> np.ndarray:
        """[K, 512] from HxWx3 uint8 crops made by snare_ros.crops.square_crop."""
        return self.encoder.encode_images(crops)

    def view_gain(self, steps: int) -> float:
        """Accuracy points (validation fold) that a second view `steps` x 45 degrees from the first adds over
        one view, for this head: how a next-best-view policy can rank vantage points before moving."""
        gains = self.meta.get("heads", {}).get(self.head_kind, {}).get("second_view_gain", {})
        return float(gains.get(str(steps % NUM_VIEWS), 0.0))

    @torch.no_grad()
    def decide(self, text_feature: np.ndarray, image_features: np.ndarray) -> Decision:
        """text_feature [512], image_features [M, N, 512] for M >= 1 candidates and N >= 1 views each."""
        text = torch.as_tensor(np.asarray(text_feature, np.float32))
        views = torch.as_tensor(np.asarray(image_features, np.float32))
        if text.ndim != 1 or views.ndim != 3 or views.shape[0] < 1 or views.shape[1] < 1 \
                or views.shape[2] != text.shape[0] or text.shape[0] != self.head.dim:
            raise ValueError(f"decide() needs text [{self.head.dim}] and views [M>=1, N>=1, {self.head.dim}], "
                             f"got {tuple(text.shape)} and {tuple(views.shape)}")
        text, views = normalise(text)[None], normalise(views)[None]
        probabilities = self.scorer(text, views).softmax(-1)[0].numpy()
        if isinstance(self.head, LagorHead):
            estimated = self.head.view_logits(views)[0].argmax(-1).numpy()
        else:
            estimated = np.full(views.shape[1:3], NO_VIEW_ESTIMATE)
        return Decision(probabilities.astype(np.float64), estimated.astype(np.int64))


def build_encoder(spec: dict, path: Path) -> Encoder | MiniLMCNNEncoder:
    kind = spec.get("kind")
    try:
        if kind == MiniLMCNNEncoder.kind:
            return MiniLMCNNEncoder.from_spec(spec)
        if kind == ClipEncoder.kind:
            return ClipEncoder(spec["path"])
    except (KeyError, TypeError, ValueError) as err:
        raise CheckpointError(f"{path}: encoder description {spec} is invalid: {err!r}") from err
    raise CheckpointError(f"{path}: unknown encoder kind {kind!r}")


def load_head(path: Path, kind: str, meta: dict, tensors: dict) -> nn.Module:
    """The head stored under `kind` in a read checkpoint, in eval mode."""
    heads = meta.get("heads", {})
    if kind not in heads:
        raise CheckpointError(f"{path}: has no {kind!r} head (it holds {sorted(heads)})")
    try:
        spec = heads[kind]
        head = build_head(spec["kind"], spec["pool"], int(spec["dim"]),
                          prior_weight=float(spec.get("prior_weight", 0.0)), members=spec.get("members", 1))
    except (KeyError, TypeError, ValueError) as err:
        raise CheckpointError(f"{path}: description of head {kind!r} is invalid: {err!r}") from err
    if list(head.parameters()):
        load_module_weights(path, head, f"heads.{kind}", tensors)
    return head.eval()


def load_grounding_model(checkpoint: str | Path | None = None, head: str = "lagor",
                         fusion: str = "features") -> GroundingModel:
    """The shipped default checkpoint when None; the head is one of HEAD_KINDS that the checkpoint holds (the
    shipped one: zero-shot, match, lagor); fusion is one of heads.FUSIONS."""
    path = Path(checkpoint) if checkpoint is not None else DEFAULT_CHECKPOINT
    if head not in HEAD_KINDS:
        raise ValueError(f"head must be one of {HEAD_KINDS}, got {head!r}")
    if fusion not in FUSIONS:
        raise ValueError(f"fusion must be one of {FUSIONS}, got {fusion!r}")
    meta, tensors = read_checkpoint(path)
    model_head = load_head(path, head, meta, tensors)
    encoder = build_encoder(meta.get("encoder", {}), path)
    if isinstance(encoder, nn.Module):
        load_module_weights(path, encoder, "encoder", tensors)
    return GroundingModel(encoder, model_head, meta, fusion)
