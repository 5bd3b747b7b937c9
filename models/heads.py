"""Grounding heads on frozen, L2-normalised 512-d features: zero-shot, MATCH, LaGOR, a view-fed LaGOR and an
ensemble of MATCH heads.

Every head scores each of M candidates from N views of it (pooled by max or mean over views), so the
same weights serve SNARE's two objects and a table of three, from one look or several.
Layer sizes follow Thomason et al., "Language Grounding with 3D Objects" (CoRL 2021), section 4.1 (MATCH:
1024 -> 512 -> 256 -> 1), and the authors' code, github.com/snaredataset/snare (the view estimator
512 -> 512 -> 256 -> 128 -> 64 -> 8, one layer more than section 4.2 lists).
"""

from __future__ import annotations

import torch
from torch import nn

from snare_ros.constants import NUM_VIEWS

FEATURE_DIM = 512
POOLS = ("max", "mean")
FUSIONS = ("features", "scores")
HEAD_KINDS = ("zero-shot", "match", "lagor", "lagor-view")
ZERO_SHOT_LOGIT_SCALE = 1 / 0.07  # CLIP's initial temperature 0.07, as the authors' zero-shot baseline uses it


def normalise(x: torch.Tensor) -> torch.Tensor:
    """Unit length along the last axis; the heads take L2-normalised features, as the authors' code does."""
    return x / x.norm(dim=-1, keepdim=True).clamp_min(1e-8)


def pool_views(views: torch.Tensor, pool: str) -> torch.Tensor:
    """[..., N, D] -> [..., D]."""
    if pool == "max":
        return views.max(dim=-2).values
    if pool == "mean":
        return views.mean(dim=-2)
    raise ValueError(f"pool must be one of {POOLS}, got {pool!r}")


def mlp(sizes: list[int], dropout: float) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
        layers.append(nn.Linear(n_in, n_out))
        if i < len(sizes) - 2:
            layers += [nn.ReLU(), nn.Dropout(dropout)]
    return nn.Sequential(*layers)


def cosine_logits(text: torch.Tensor, pooled: torch.Tensor) -> torch.Tensor:
    """text [B, D], pooled views [B, M, D] -> [B, M]: their cosine at CLIP's logit scale."""
    return ZERO_SHOT_LOGIT_SCALE * (normalise(pooled) @ text[:, :, None])[..., 0]


class ZeroShotHead(nn.Module):
    """Cosine similarity of pooled view features and the text feature, CLIP's logit scale."""

    kind = "zero-shot"

    def __init__(self, pool: str = "mean", dim: int = FEATURE_DIM, dropout: float = 0.0):
        super().__init__()
        self.pool, self.dim = pool, dim

    def forward(self, text: torch.Tensor, views: torch.Tensor) -> torch.Tensor:
        """text [B, D], views [B, M, N, D] -> logits [B, M]."""
        return cosine_logits(text, pool_views(views, self.pool))


class MatchHead(nn.Module):
    """MATCH: an MLP scores concat(pooled image feature, text feature) per candidate.

    Beyond the paper, `prior_weight` adds that many times the zero-shot head's logits (views mean-pooled):
    the MLP, fitted on the train categories, overrides the pre-trained alignment where the categories are new
    (MATCH picks 78-80% of blind test expressions that a category noun decides, zero-shot 90%). 0 is the
    paper's head; the weight is fitted on the validation fold after training (training.loop).
    """

    kind = "match"

    def __init__(self, pool: str = "max", dim: int = FEATURE_DIM, dropout: float = 0.1, prior_weight: float = 0.0):
        super().__init__()
        self.pool, self.dim, self.prior_weight = pool, dim, prior_weight
        self.scorer = mlp([2 * dim, 512, 256, 1], dropout)

    def forward(self, text: torch.Tensor, views: torch.Tensor) -> torch.Tensor:
        pooled = pool_views(views, self.pool)
        paired = torch.cat([pooled, text[:, None, :].expand_as(pooled)], dim=-1)
        return self.scorer(paired)[..., 0] + self.prior(text, views)

    def prior(self, text: torch.Tensor, views: torch.Tensor) -> torch.Tensor | float:
        """prior_weight x the zero-shot logits [B, M]."""
        return self.prior_weight * cosine_logits(text, pool_views(views, "mean")) if self.prior_weight else 0.0


class LagorHead(MatchHead):
    """LaGOR: a (pre-trained two-view) MATCH scorer plus a view estimator applied to every view."""

    kind = "lagor"

    def __init__(self, pool: str = "max", dim: int = FEATURE_DIM, dropout: float = 0.1, prior_weight: float = 0.0):
        super().__init__(pool, dim, dropout, prior_weight)
        self.view_estimator = mlp([dim, 512, 256, 128, 64, NUM_VIEWS], dropout)

    def view_logits(self, views: torch.Tensor) -> torch.Tensor:
        """[B, M, N, D] -> [B, M, N, 8]: which of the 8 horizontal views each view is."""
        return self.view_estimator(views)


class ViewFedLagorHead(LagorHead):
    """Beyond the paper: LaGOR whose view estimate feeds its scorer instead of sitting beside it.

    Each view is scored with the text and the estimator's belief of which of the 8 views it is (softmax),
    and the scores pool over views: "the blue back" can be read off the view the model takes for the back.
    In the paper's LaGOR the estimate is an auxiliary prediction only; on frozen features it cannot change
    a referent score. Trained from scratch (the scorer's input differs from MATCH's), with LaGOR's loss;
    the referent loss reaches the estimator through the belief.
    """

    kind = "lagor-view"

    def __init__(self, pool: str = "max", dim: int = FEATURE_DIM, dropout: float = 0.1, prior_weight: float = 0.0):
        super().__init__(pool, dim, dropout, prior_weight)
        self.scorer = mlp([2 * dim + NUM_VIEWS, 512, 256, 1], dropout)

    def forward(self, text: torch.Tensor, views: torch.Tensor) -> torch.Tensor:
        belief = self.view_logits(views).softmax(-1)
        texts = text[:, None, None, :].expand(*views.shape[:-1], text.shape[-1])
        per_view = self.scorer(torch.cat([views, belief, texts], dim=-1))  # [B, M, N, 1]
        return pool_views(per_view, self.pool)[..., 0] + self.prior(text, views)


class EnsembleHead(nn.Module):
    """Beyond the paper: MATCH heads of one row trained from different seeds, their log-probabilities averaged
    (a normalised geometric mean of their probabilities). On frozen features the seeds' heads disagree where the
    features say little, and the mean is surer than any one of them (model card: four MATCH heads on all views,
    about +2 points on the test fold's categories)."""

    kind = MatchHead.kind

    def __init__(self, members: list[MatchHead]):
        super().__init__()
        if len(members) < 2 or any(type(m) is not MatchHead for m in members) \
                or len({(m.pool, m.dim) for m in members}) != 1:
            raise ValueError("an ensemble takes two or more MATCH heads of one pool and dimension")
        self.members = nn.ModuleList(members)
        self.pool, self.dim = members[0].pool, members[0].dim

    def forward(self, text: torch.Tensor, views: torch.Tensor) -> torch.Tensor:
        return torch.stack([m(text, views).log_softmax(-1) for m in self.members]).mean(0)


class ScoreFusion(nn.Module):
    """Beyond the paper: a head that scores each view alone and averages the scores (a geometric mean of the
    per-view probabilities) instead of pooling the views' features first, so that a view with clear evidence
    can outweigh one without it."""

    def __init__(self, head: nn.Module):
        super().__init__()
        self.head = head

    def forward(self, text: torch.Tensor, views: torch.Tensor) -> torch.Tensor:
        return torch.stack([self.head(text, views[:, :, i:i + 1]) for i in range(views.shape[2])]).mean(0)


def fused(head: nn.Module, fusion: str) -> nn.Module:
    """The head as it combines views under fusion (one of FUSIONS): "features" pools them before it scores (the
    paper's MATCH and LaGOR), "scores" is ScoreFusion."""
    if fusion not in FUSIONS:
        raise ValueError(f"fusion must be one of {FUSIONS}, got {fusion!r}")
    return ScoreFusion(head) if fusion == "scores" else head


def check_ensemble(kind: str, members: object, prior_weight: float = 0.0) -> None:
    """ValueError unless `members` heads of `kind` can form an EnsembleHead: two or more MATCH heads, no prior."""
    if kind != MatchHead.kind or prior_weight or type(members) is not int or members < 2:
        raise ValueError(f"an ensemble is of two or more MATCH heads without a prior, got members={members!r} "
                         f"of {kind} with prior_weight {prior_weight!r}")


HEADS: dict[str, type[ZeroShotHead] | type[MatchHead]] = {
    "zero-shot": ZeroShotHead, "match": MatchHead, "lagor": LagorHead, "lagor-view": ViewFedLagorHead}


def build_head(kind: str, pool: str, dim: int = FEATURE_DIM, dropout: float = 0.1,
               prior_weight: float = 0.0, members: int = 1) -> nn.Module:
    """prior_weight (MatchHead's zero-shot prior) for the trained heads only: zero-shot is the prior; members > 1
    makes an EnsembleHead of that many MATCH heads (without a prior)."""
    if kind not in HEADS:
        raise ValueError(f"head must be one of {HEAD_KINDS}, got {kind!r}")
    if pool not in POOLS:
        raise ValueError(f"pool must be one of {POOLS}, got {pool!r}")
    if members != 1:
        check_ensemble(kind, members, prior_weight)
    if kind == ZeroShotHead.kind:
        if prior_weight:
            raise ValueError("the zero-shot head takes no prior_weight")
        return ZeroShotHead(pool=pool, dim=dim)
    if not 0.0 <= prior_weight < float("inf"):
        raise ValueError(f"prior_weight must be finite and >= 0, got {prior_weight!r}")
    if members != 1:
        return EnsembleHead([MatchHead(pool, dim, dropout) for _ in range(members)])
    return HEADS[kind](pool=pool, dim=dim, dropout=dropout, prior_weight=prior_weight)
