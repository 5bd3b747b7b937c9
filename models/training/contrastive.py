"""CLIP-style pre-training of the offline encoder pair on captions of SimSNARE's train-fold views, then frozen.

Like CLIP, the pair learns from images and text about what each image shows (per-view captions, see
snare_ros.dataset.simsnare.captions), not from the referring expressions the grounding heads learn
from. Each step takes a batch of views, another view of each one's object (so the features must tell
views apart) and a view of another object of its category (so they must tell look-alikes apart); a
caption is a positive of every image in the batch its facts are true of, not just of its own.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch
import torch.nn.functional as F  # noqa: N812
from tqdm import tqdm

from snare_ros.constants import NUM_VIEWS
from snare_ros.dataset.simsnare.captions import counterfactual, object_captions, view_facts
from snare_ros.dataset.snare_format import view_key

from ..encoders import (
    MiniLMCNNEncoder,
    PhraseTable,
    minilm_embeddings,
    object_pixels,
    resize_crops,
    silhouette_log_aspect,
)
from ..heads import FEATURE_DIM, normalise


@dataclass(frozen=True)
class ContrastiveConfig:
    epochs: int = 5
    batch_size: int = 64  # anchor views per step; the step holds three times as many images
    lr: float = 1e-3
    weight_decay: float = 1e-4
    resolution: int = 64
    pooled: bool = False  # the encoder spec's: SmallImageNet's channel maxima beside its spatial read-out
    max_shift: int = 3
    captions_per_view: int = 3
    # Weight of a linear read-out of each view's part facts (part:<role>, lacks:<role>) from its image feature:
    # one classifier per part role across every category, so the features say "has a lid" in a way that does
    # not depend on the category (the probes: part presence carries poorly to unseen categories). 0 = off.
    part_loss_weight: float = 0.0
    # Counterfactual captions made per view (captions.counterfactual: false of it by one fact); each anchor of a
    # batch brings one as a hard negative its image must rank below its true captions. 0 = off.
    counterfactuals_per_view: int = 0
    # Weight of the image net's part map (SmallImageNet's part_roles: whether each cell of the crop shows a
    # part of each role, one 1x1 convolution of the third block's map for every category) fitted to the
    # rendered segmentation (dataset parts/); each role's highest probability joins the read-out. 0 = none.
    part_map_weight: float = 0.0
    # Weight of a linear read-out of each view's silhouette proportion (log height/width of the object's pixels
    # in the crop) from its image feature. Captions never compare proportions, so without it nothing asks the
    # feature to keep them, and "the taller one" cannot be read on a new category although one view's silhouette
    # decides SimSNARE's proportion comparatives 89% of the time. 0 = off.
    proportion_loss_weight: float = 0.0


def views_fingerprint(views_dir: str | Path, object_ids: list[str]) -> str:
    """Digest of the objects' view files (paths and modification times): a view rendered again changes it."""
    paths = [Path(views_dir) / f"{view_key(o, v)}.png" for o in object_ids for v in range(NUM_VIEWS)]
    stamps = [f"{p}:{p.stat().st_mtime_ns}" if p.is_file() else str(p) for p in paths]
    return hashlib.sha256("|".join(stamps).encode()).hexdigest()[:16]


def load_view_images(views_dir: str | Path, object_ids: list[str], resolution: int,
                     cache_dir: str | Path | None = None, labels: bool = False) -> np.ndarray:
    """[O, 8, r, r, 3] uint8 from views/<id>-<6..13>.png, resized as encode_images resizes crops; with
    labels, [O, 8, r, r] of a per-pixel annotation in the same layout (parts/), nearest-neighbour resized."""
    paths = [Path(views_dir) / f"{view_key(o, v)}.png" for o in object_ids for v in range(NUM_VIEWS)]
    digest = hashlib.sha256(f"{resolution}|{labels}|{views_fingerprint(views_dir, object_ids)}".encode())
    cache = Path(cache_dir) / f"views-{digest.hexdigest()[:16]}.npy" if cache_dir else None
    if cache is not None and cache.is_file():
        return np.load(cache)
    images = np.empty((len(object_ids), NUM_VIEWS, resolution, resolution, *([] if labels else [3])), np.uint8)
    for i, path in enumerate(tqdm(paths, desc="loading views", leave=False)):
        image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED if labels else cv2.IMREAD_COLOR)
        if image is None:
            raise FileNotFoundError(f"{path}: view image missing or unreadable"
                                    + (" (datasets rendered before part crops were kept: run the dataset "
                                       "command again)" if labels else ""))
        images[i // NUM_VIEWS, i % NUM_VIEWS] = (
            cv2.resize(image, (resolution, resolution), interpolation=cv2.INTER_NEAREST) if labels
            else resize_crops([cv2.cvtColor(image, cv2.COLOR_BGR2RGB)], resolution)[0])
    if cache is not None:
        cache.parent.mkdir(parents=True, exist_ok=True)
        np.save(cache, images)
    return images


def part_classes(objects: list[dict], part_maps: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Part index + 1 maps [O, 8, r, r] (dataset parts/) -> a class per pixel, the same for every category:
    0 no object, 1 a part no expression names (a body, a seat), 2 + i the i-th of the named roles (sorted)."""
    roles = sorted({role for obj in objects for role in obj["attributes"]["parts"]})
    classes = np.zeros_like(part_maps)
    for o, obj in enumerate(objects):
        if "part_roles" not in obj:
            raise ValueError("objects.json has no part_roles (made before part crops were kept): run the dataset "
                             "command again")
        named = obj["attributes"]["parts"]
        lookup = np.array([0, *(2 + roles.index(r) if r in named else 1 for r in obj["part_roles"])], np.uint8)
        classes[o] = lookup[np.minimum(part_maps[o], len(lookup) - 1)]
    return classes, roles


def shifted(images: torch.Tensor, max_shift: int, generator: torch.Generator) -> torch.Tensor:
    """Random per-image translation of [B, H, W, C] (the crops' borders are background, so rolling is
    harmless; an annotation stacked as a channel moves with its image)."""
    if max_shift == 0:
        return images
    shifts = torch.randint(-max_shift, max_shift + 1, (len(images), 2), generator=generator)
    return torch.stack([img.roll((int(dy), int(dx)), dims=(0, 1)) for img, (dy, dx) in zip(images, shifts,
                                                                                            strict=True)])


@dataclass(frozen=True)
class CaptionSet:
    """Captions of every view with their facts as multi-hot rows, and each view's facts likewise."""

    texts: list[str]
    image_of_caption: torch.Tensor  # [C] flat image index (object row * 8 + view)
    caption_facts: torch.Tensor  # [C, F] float 0/1
    image_facts: torch.Tensor  # [O * 8, F] float 0/1
    captions_of_image: list[torch.Tensor]  # flat image index -> caption rows
    vocabulary: dict[str, int]  # fact -> column
    counterfactuals_of_image: list[torch.Tensor]  # flat image index -> rows of captions false of it by one fact

    def part_columns(self) -> torch.Tensor:
        """Columns of the facts about parts: which a view shows, which its object lacks."""
        return torch.tensor([i for fact, i in self.vocabulary.items() if fact.startswith(("part:", "lacks:"))],
                            dtype=torch.long)

    @classmethod
    def build(cls, objects: list[dict], per_view: int, rng: np.random.Generator,
              counterfactuals_per_view: int = 0) -> CaptionSet:
        images = [view_facts(obj, v) for obj in objects for v in range(NUM_VIEWS)]
        roles: dict[str, set[str]] = {}
        for obj in objects:
            roles.setdefault(obj["category"], set()).update(obj["attributes"]["parts"])
        absent = [tuple(sorted(roles[obj["category"]] - set(obj["attributes"]["parts"]))) for obj in objects]
        captions = [(o * NUM_VIEWS + v, text, facts) for o, obj in enumerate(objects)
                    for v, view in enumerate(object_captions(obj, rng, per_view, absent[o])) for text, facts in view]
        false = [(o * NUM_VIEWS + v, *counterfactual(obj, v, rng, absent[o])) for o, obj in enumerate(objects)
                 for v in range(NUM_VIEWS) for _ in range(counterfactuals_per_view)]
        vocabulary = {fact: i for i, fact in enumerate(sorted(set().union(*images, *(c[2] for c in false))))}

        def multi_hot(sets: list[frozenset[str]]) -> torch.Tensor:
            out = torch.zeros((len(sets), len(vocabulary)))
            for row, facts in enumerate(sets):
                out[row, [vocabulary[f] for f in facts]] = 1.0
            return out

        def rows_of_image(image_of_row: torch.Tensor, offset: int) -> list[torch.Tensor]:
            order = torch.argsort(image_of_row, stable=True) + offset
            return list(order.split(torch.bincount(image_of_row, minlength=len(images)).tolist()))

        image_of_caption = torch.tensor([c[0] for c in captions + false], dtype=torch.long)
        return cls([c[1] for c in captions + false], image_of_caption, multi_hot([c[2] for c in captions + false]),
                   multi_hot(images), rows_of_image(image_of_caption[:len(captions)], 0), vocabulary,
                   rows_of_image(image_of_caption[len(captions):], len(captions)))


def true_of(caption_facts: torch.Tensor, image_facts: torch.Tensor) -> torch.Tensor:
    """[T, I] bool: caption t's facts are all facts of image i."""
    return (caption_facts @ (1.0 - image_facts).T) == 0


def contrastive_loss(text: torch.Tensor, images: torch.Tensor, scale: torch.Tensor,
                     positive: torch.Tensor) -> torch.Tensor:
    """Symmetric InfoNCE over text [T, D] and images [N, D], with every true pair of the batch (positive
    [T, N]) in the targets; a text true of no image of the batch (a hard negative) only competes for the
    images."""
    logits = scale.exp().clamp(max=100.0) * F.normalize(text, dim=-1) @ F.normalize(images, dim=-1).T
    target = positive.float()
    true = target.sum(1) > 0
    loss_text = -(target[true] / target[true].sum(1, keepdim=True) * logits[true].log_softmax(dim=1)).sum(1).mean()
    loss_image = -(target.T / target.sum(0)[:, None] * logits.T.log_softmax(dim=1)).sum(dim=1).mean()
    return (loss_text + loss_image) / 2


def batch_images(anchors: torch.Tensor, category_of: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """Flat image indices: the anchors, another view of each anchor's object, a view of another object
    of its category (or any other object when it is its category's only one)."""
    objects, views = anchors // NUM_VIEWS, anchors % NUM_VIEWS
    other_view = (views + torch.randint(1, NUM_VIEWS, views.shape, generator=generator)) % NUM_VIEWS
    same_category = (category_of[None, :] == category_of[objects][:, None]).float()
    score = torch.rand(len(anchors), len(category_of), generator=generator) + 2 * same_category
    score[torch.arange(len(anchors)), objects] = -1.0
    look_alike = score.argmax(dim=1)
    any_view = torch.randint(NUM_VIEWS, views.shape, generator=generator)
    return torch.cat([anchors, objects * NUM_VIEWS + other_view, look_alike * NUM_VIEWS + any_view])


def one_of(rows_of_image: list[torch.Tensor], images: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """One row drawn from each image's rows, for the images that have any."""
    options = [rows_of_image[i] for i in images.tolist() if len(rows_of_image[i])]
    return torch.stack([o[torch.randint(len(o), (1,), generator=generator)][0] for o in options]) if options \
        else torch.zeros(0, dtype=torch.long)


def part_map_loss(logits: torch.Tensor, classes: torch.Tensor) -> torch.Tensor:
    """Binary cross-entropy of each cell's role logits [B, R, h, w] against whether any of the cell's pixels
    shows that role (classes [B, H, W] as part_classes gives them, H and W multiples of h and w), the cells
    with a role and those without weighed alike: parts cover few cells, and a detector that never fires
    would otherwise be nearly right."""
    count, n_roles, h, w = logits.shape
    height, width = classes.shape[1:]
    n_classes = 2 + n_roles
    cell = (torch.arange(height)[:, None] // (height // h)) * w + torch.arange(width)[None, :] // (width // w)
    index = (torch.arange(count)[:, None, None] * h * w + cell) * n_classes + classes.long()
    cover = torch.bincount(index.flatten(), minlength=count * h * w * n_classes).view(count, h, w, n_classes)
    shown = cover[..., 2:].permute(0, 3, 1, 2) > 0
    loss = F.binary_cross_entropy_with_logits(logits, shown.float(), reduction="none")
    return torch.stack([loss[cells].mean() for cells in (shown, ~shown) if cells.any()]).mean()


def train_encoder(objects: list[dict], images: np.ndarray, config: ContrastiveConfig, seed: int = 0,
                  progress: bool = True, part_maps: np.ndarray | None = None) -> MiniLMCNNEncoder:
    """Pre-train projection + CNN on captions of the objects' views (images[i] are objects[i]'s 8 views;
    part_maps[i] their part crops, needed by config.part_map_weight); returned frozen."""
    torch.manual_seed(seed)
    generator = torch.Generator().manual_seed(seed)
    captions = CaptionSet.build(objects, config.captions_per_view, np.random.default_rng(seed),
                                config.counterfactuals_per_view)
    table = PhraseTable(captions.texts)
    phrase_embeddings = minilm_embeddings(table.phrases, progress=progress)
    categories = sorted({obj["category"] for obj in objects})
    category_of = torch.tensor([categories.index(obj["category"]) for obj in objects])
    flat_images = torch.from_numpy(images).flatten(0, 1)
    roles: list[str] = []
    if config.part_map_weight:
        if part_maps is None:
            raise ValueError("contrastive.part_map_weight needs the views' part crops")
        classes, roles = part_classes(objects, part_maps)
        flat_images = torch.cat([flat_images, torch.from_numpy(classes).flatten(0, 1)[..., None]], dim=-1)
    encoder = MiniLMCNNEncoder(config.resolution, config.pooled, tuple(roles))
    scale = torch.nn.Parameter(torch.tensor(float(np.log(1 / 0.07))))
    part_columns = captions.part_columns()
    part_readout = torch.nn.Linear(FEATURE_DIM, len(part_columns)) if config.part_loss_weight else None
    proportion_readout = torch.nn.Linear(FEATURE_DIM, 1) if config.proportion_loss_weight else None
    # Once for every view: a shift of a few pixels leaves a crop's proportion as it is (its margins are wider).
    proportions = silhouette_log_aspect(object_pixels(flat_images[..., :3])) if proportion_readout else None
    readouts = [r for r in (part_readout, proportion_readout) if r is not None]
    parameters = [*encoder.parameters(), scale, *(q for r in readouts for q in r.parameters())]
    optimiser = torch.optim.AdamW(parameters, lr=config.lr, weight_decay=config.weight_decay)
    steps = config.epochs * ((len(flat_images) + config.batch_size - 1) // config.batch_size)
    schedule = torch.optim.lr_scheduler.OneCycleLR(optimiser, max_lr=config.lr, total_steps=steps)
    bar = tqdm(total=steps, desc="contrastive encoder", disable=not progress)
    for _ in range(config.epochs):
        encoder.train()
        for anchors in torch.randperm(len(flat_images), generator=generator).split(config.batch_size):
            members = batch_images(anchors, category_of, generator)
            rows = torch.cat([one_of(captions.captions_of_image, members, generator),
                              one_of(captions.counterfactuals_of_image, anchors, generator)])
            positive = true_of(captions.caption_facts[rows], captions.image_facts[members])
            batch = shifted(flat_images[members], config.max_shift, generator)
            image_features, part_logits = encoder.image_net.features_and_part_map(batch[..., :3])
            loss = contrastive_loss(encoder.compose_text(table, rows.tolist(), phrase_embeddings), image_features,
                                    scale, positive)
            if part_readout is not None:
                loss = loss + config.part_loss_weight * F.binary_cross_entropy_with_logits(
                    part_readout(normalise(image_features)), captions.image_facts[members][:, part_columns])
            if proportion_readout is not None:
                loss = loss + config.proportion_loss_weight * F.mse_loss(
                    proportion_readout(normalise(image_features))[:, 0], proportions[members])
            if part_logits is not None:
                loss = loss + config.part_map_weight * part_map_loss(part_logits, batch[..., 3])
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            schedule.step()
            bar.update()
            bar.set_postfix(loss=f"{loss.item():.3f}")
    bar.close()
    encoder.eval()
    for parameter in encoder.parameters():
        parameter.requires_grad_(False)
    return encoder
