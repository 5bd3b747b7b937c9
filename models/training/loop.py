"""Training and evaluating heads the paper's way, on FeatureFolds.

Protocol (the SNARE authors'): Adam, batch 64, 50 epochs, label smoothing 0.1, the epoch with the best
validation accuracy is kept; evaluation runs every fold 8 times, once per starting view, and pools.
Two-view sets take the start view plus a second, different view drawn from a seeded generator.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, replace

import numpy as np
import torch
import torch.nn.functional as F  # noqa: N812
from torch import nn
from tqdm import tqdm

from snare_ros.constants import NUM_VIEWS

from ..heads import EnsembleHead, LagorHead, MatchHead, ViewFedLagorHead, build_head, check_ensemble
from .features import UNLABELLED, FeatureFold
from .phenomena import PHENOMENA, phenomena

VIEW_SETS = {"one": 1, "two": 2, "all": NUM_VIEWS}
PRIOR_WEIGHTS = (0.0, 0.125, 0.25, 0.5, 1.0)  # heads.MatchHead's prior_weight, tried on the validation fold
EVAL_BATCH = 4096
ENSEMBLE_SEED_STEP = 1000  # member k of a row's ensemble trains with seed + k * this: member 0 is the row's seed


@dataclass(frozen=True)
class RunSpec:
    """One row of the results table: a head, the views it sees, how it pools them."""

    name: str
    head: str
    views: str
    pool: str
    init: str | None = None  # the row whose trained head this one starts from (LaGOR: two-view MATCH)
    prior: bool = False  # init's trained head as it is, plus a zero-shot prior whose weight is fitted on val
    members: int = 1  # > 1: an ensemble (heads.EnsembleHead); member k trains with seed + k * ENSEMBLE_SEED_STEP


@dataclass(frozen=True)
class TrainConfig:
    epochs: int = 50
    batch_size: int = 64
    lr_match: float = 1e-3
    lr_lagor: float = 5e-5
    lr_view: float | None = None  # LaGOR's view estimator; None = lr_lagor, as the authors train it
    dropout: float = 0.1
    label_smoothing: float = 0.1
    view_loss_weight: float = 1.0
    referent_loss_weight: float = 0.2


@dataclass
class Evaluation:
    """Accuracy (%) All / Visual / Blind pooled over the 8 start views; probabilities [8, R, M]."""

    probabilities: np.ndarray
    metrics: dict[str, float] = field(default_factory=dict)


@dataclass
class TrainedHead:
    spec: RunSpec
    seed: int
    head: nn.Module
    best_epoch: int
    val: Evaluation
    test: Evaluation | None


def sample_views(batch: int, candidates: int, view_set: str, generator: torch.Generator,
                 start: int | None = None, second_offset: int | None = None) -> torch.Tensor:
    """View indices [B, M, n]: the start view (random unless given), then a different view (random, or
    second_offset 45-degree steps on from the start)."""
    count = VIEW_SETS[view_set]
    if count == NUM_VIEWS:
        return torch.arange(NUM_VIEWS).expand(batch, candidates, NUM_VIEWS)
    if start is None:
        first = torch.randint(NUM_VIEWS, (batch, candidates), generator=generator)
    else:
        first = torch.full((batch, candidates), start)
    if count == 1:
        return first[..., None]
    if second_offset is None:
        offset = torch.randint(1, NUM_VIEWS, (batch, candidates), generator=generator)
    else:
        offset = torch.full((batch, candidates), second_offset)
    return torch.stack([first, (first + offset) % NUM_VIEWS], dim=-1)


def circular_view_error(estimated: torch.Tensor, true: torch.Tensor) -> torch.Tensor:
    diff = (estimated - true) % NUM_VIEWS
    return torch.minimum(diff, NUM_VIEWS - diff)


def accuracy_split(correct: torch.Tensor, visual: torch.Tensor) -> dict[str, float]:
    """correct [P, R] bool over passes and records -> % All / Visual / Blind."""
    visual = visual.expand_as(correct)

    def pct(mask: torch.Tensor) -> float:
        return float(100.0 * correct[mask].float().mean()) if mask.any() else float("nan")

    return {"all": pct(torch.ones_like(correct)), "visual": pct(visual), "blind": pct(~visual)}


def phenomenon_accuracy(correct: torch.Tensor, annotations: list[str]) -> dict[str, float]:
    """correct [P, R] -> % per phenomenon (phenomena.PHENOMENA) over the records showing it, and their count."""
    shown = [phenomena(a) for a in annotations]
    out = {}
    for name in PHENOMENA:
        rows = torch.tensor([name in s for s in shown])
        if rows.any():
            out[name] = float(100.0 * correct[:, rows].float().mean())
            out[f"{name} n"] = float(rows.sum())
    return out


@torch.no_grad()
def evaluate(head: nn.Module, fold: FeatureFold, view_set: str, seed: int,
             second_offset: int | None = None) -> Evaluation:
    """Run the fold once per starting view; view-estimation accuracy too when the head has one."""
    head.eval()
    candidates = fold.object_index.shape[1]
    passes, view_hits, view_near = [], [], []
    for start in range(NUM_VIEWS):
        generator = torch.Generator().manual_seed(1000 * seed + start)
        views = sample_views(len(fold), candidates, view_set, generator, start, second_offset)
        probs = []
        for rows in torch.arange(len(fold)).split(EVAL_BATCH):
            text, feats = fold.batch(rows, views[rows])
            probs.append(head(text, feats).softmax(-1))
            if isinstance(head, LagorHead):
                error = circular_view_error(head.view_logits(feats).argmax(-1), views[rows])
                view_hits.append((error == 0).float().flatten())
                view_near.append((error <= 1).float().flatten())
        passes.append(torch.cat(probs))
    probabilities = torch.stack(passes)
    metrics: dict[str, float] = {}
    if fold.labelled:
        correct = probabilities.argmax(-1) == fold.labels
        metrics = accuracy_split(correct, fold.visual)
        metrics |= phenomenon_accuracy(correct, [r.annotation for r in fold.records])
    if view_hits:
        metrics["view_exact"] = float(100.0 * torch.cat(view_hits).mean())
        metrics["view_within_one"] = float(100.0 * torch.cat(view_near).mean())
    return Evaluation(probabilities.numpy(), metrics)


def second_view_gains(head: nn.Module, fold: FeatureFold, seed: int) -> dict[str, float]:
    """Accuracy points a second view k = 1..7 steps (of 45 degrees) from the first adds over one view."""
    single = evaluate(head, fold, "one", seed).metrics["all"]
    return {str(k): evaluate(head, fold, "two", seed, k).metrics["all"] - single for k in range(1, NUM_VIEWS)}


def training_loss(head: nn.Module, text: torch.Tensor, feats: torch.Tensor, views: torch.Tensor,
                  labels: torch.Tensor, config: TrainConfig) -> torch.Tensor:
    """MATCH: smoothed CE on the referent. LaGOR: L_v (CE per view, averaged over objects) + 0.2 L_s."""
    referent = F.cross_entropy(head(text, feats), labels, label_smoothing=config.label_smoothing)
    if not isinstance(head, LagorHead):
        return referent
    view_logits = head.view_logits(feats)
    per_view = F.cross_entropy(view_logits.flatten(0, 2), views.flatten(), reduction="none",
                               label_smoothing=config.label_smoothing)
    view_loss = per_view.view(views.shape).mean(dim=(0, 1)).sum()
    return config.view_loss_weight * view_loss + config.referent_loss_weight * referent


def parameter_groups(head: nn.Module, config: TrainConfig) -> list[dict]:
    """MATCH at lr_match; LaGOR's scorer (fine-tuned from MATCH) at lr_lagor; the view-fed scorer, new, at
    lr_match; view estimators at lr_view."""
    if not isinstance(head, LagorHead):
        return [{"params": head.parameters(), "lr": config.lr_match}]
    scorer_lr = config.lr_match if isinstance(head, ViewFedLagorHead) else config.lr_lagor
    return [{"params": head.scorer.parameters(), "lr": scorer_lr},
            {"params": head.view_estimator.parameters(), "lr": config.lr_view or config.lr_lagor}]


def fit(head: nn.Module, spec: RunSpec, folds: dict[str, FeatureFold], config: TrainConfig, seed: int,
        progress: bool) -> tuple[int, dict, Evaluation]:
    """Train for the configured epochs; (best epoch, its weights, its validation result)."""
    train, val = folds["train"], folds["val"]
    optimiser = torch.optim.Adam(parameter_groups(head, config))
    generator = torch.Generator().manual_seed(seed)
    labelled = torch.nonzero(train.labels != UNLABELLED)[:, 0]
    candidates = train.object_index.shape[1]
    best: tuple[int, dict, Evaluation] | None = None
    epochs = tqdm(range(1, config.epochs + 1), desc=f"{spec.name} seed {seed}", disable=not progress, leave=False)
    for epoch in epochs:
        head.train()
        for rows in labelled[torch.randperm(len(labelled), generator=generator)].split(config.batch_size):
            views = sample_views(len(rows), candidates, spec.views, generator)
            text, feats = train.batch(rows, views)
            loss = training_loss(head, text, feats, views, train.labels[rows], config)
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
        current = evaluate(head, val, spec.views, seed)
        if best is None or current.metrics["all"] > best[2].metrics["all"]:
            best = (epoch, copy.deepcopy(head.state_dict()), current)
        epochs.set_postfix(val=f"{current.metrics['all']:.1f}", best=f"{best[2].metrics['all']:.1f}")
    if best is None:
        raise ValueError("train.epochs must be at least 1")
    return best


def fit_prior(spec: RunSpec, folds: dict[str, FeatureFold], seed: int, trained: nn.Module) -> TrainedHead:
    """The trained head with the PRIOR_WEIGHTS weight best on val (the smallest of equals); nothing retrained."""
    head = build_head(spec.head, spec.pool, trained.dim)
    if not isinstance(head, MatchHead):
        raise ValueError(f"row {spec.name!r}: a prior is for a trained head (match, lagor, lagor-view), "
                         f"not {spec.head}")
    head.load_state_dict(trained.state_dict())
    best: tuple[float, Evaluation] | None = None
    for weight in PRIOR_WEIGHTS:
        head.prior_weight = weight
        current = evaluate(head, folds["val"], spec.views, seed)
        if best is None or current.metrics["all"] > best[1].metrics["all"]:
            best = (weight, current)
    head.prior_weight = best[0]
    test = evaluate(head, folds["test"], spec.views, seed) if "test" in folds else None
    return TrainedHead(spec, seed, head, 0, best[1], test)


def train_head(spec: RunSpec, folds: dict[str, FeatureFold], config: TrainConfig, seed: int,
               init: nn.Module | None = None, progress: bool = True) -> TrainedHead:
    """Train one head (zero-shot only evaluates); LaGOR starts from `init`, a trained two-view MATCH; a prior
    row fits only its prior's weight to `init`; an ensemble row trains each of its members."""
    if isinstance(init, EnsembleHead):
        raise ValueError(f"row {spec.name!r}: starts from an ensemble; a row starts from one trained head")
    if spec.prior:
        if init is None:
            raise ValueError(f"row {spec.name!r}: a prior row needs init, the row whose trained head it takes")
        return fit_prior(spec, folds, seed, init)
    if spec.members != 1:
        return train_ensemble(spec, folds, config, seed, init, progress)
    torch.manual_seed(seed)
    head = build_head(spec.head, spec.pool, folds["train"].texts.shape[1], config.dropout)
    if init is not None:
        head.load_state_dict(init.state_dict(), strict=False)
    if list(head.parameters()):
        best_epoch, best_state, best_val = fit(head, spec, folds, config, seed, progress)
        head.load_state_dict(best_state)
    else:
        best_epoch, best_val = 0, evaluate(head, folds["val"], spec.views, seed)
    head.eval()
    test = evaluate(head, folds["test"], spec.views, seed) if "test" in folds else None
    return TrainedHead(spec, seed, head, best_epoch, best_val, test)


def train_ensemble(spec: RunSpec, folds: dict[str, FeatureFold], config: TrainConfig, seed: int,
                   init: nn.Module | None, progress: bool) -> TrainedHead:
    """Each member as the row's head alone would train with its own seed; evaluated with the row's seed. The best
    epoch reported is the latest of the members'."""
    if init is not None:
        raise ValueError(f"row {spec.name!r}: an ensemble is of two or more MATCH heads trained from scratch, "
                         "without init")
    try:
        check_ensemble(spec.head, spec.members)
    except ValueError as err:
        raise ValueError(f"row {spec.name!r}: an ensemble is of two or more MATCH heads trained from scratch "
                         f"({err})") from err
    member_spec = replace(spec, members=1)
    members = [train_head(member_spec, folds, config, seed + k * ENSEMBLE_SEED_STEP, progress=progress)
               for k in range(spec.members)]
    head = EnsembleHead([m.head for m in members]).eval()
    test = evaluate(head, folds["test"], spec.views, seed) if "test" in folds else None
    return TrainedHead(spec, seed, head, max(m.best_epoch for m in members),
                       evaluate(head, folds["val"], spec.views, seed), test)
