"""CLIP-style training of the offline encoder pair on SimSNARE's train fold, then frozen.

Each step pairs an expression with a random view of its referent; the record's distractor (same
category in SimSNARE's adversarial folds) joins the batch as a hard negative image. Pairs that share an
object or an expression are positives of each other, not negatives.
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

from snare_ros.dataset.snare_format import NUM_VIEWS, Record, view_key

from .encoders import MiniLMCNNEncoder, minilm_embeddings, resize_crops


@dataclass(frozen=True)
class ContrastiveConfig:
    epochs: int = 10
    batch_size: int = 128
    lr: float = 1e-3
    weight_decay: float = 1e-4
    resolution: int = 64
    max_shift: int = 3


def load_view_images(views_dir: str | Path, object_ids: list[str], resolution: int,
                     cache_dir: str | Path | None = None) -> np.ndarray:
    """[O, 8, r, r, 3] uint8 from views/<id>-<6..13>.png, resized as encode_images resizes crops."""
    paths = [Path(views_dir) / f"{view_key(o, v)}.png" for o in object_ids for v in range(NUM_VIEWS)]
    stamps = [f"{p}:{p.stat().st_mtime_ns}" if p.is_file() else str(p) for p in paths]
    digest = hashlib.sha256("|".join([str(resolution), *stamps]).encode()).hexdigest()[:16]
    cache = Path(cache_dir) / f"views-{digest}.npy" if cache_dir else None
    if cache is not None and cache.is_file():
        return np.load(cache)
    images = np.empty((len(object_ids), NUM_VIEWS, resolution, resolution, 3), np.uint8)
    for i, path in enumerate(tqdm(paths, desc="loading views", leave=False)):
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            raise FileNotFoundError(f"{path}: view image missing or unreadable")
        images[i // NUM_VIEWS, i % NUM_VIEWS] = resize_crops([cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)], resolution)[0]
    if cache is not None:
        cache.parent.mkdir(parents=True, exist_ok=True)
        np.save(cache, images)
    return images


def shifted(images: torch.Tensor, max_shift: int, generator: torch.Generator) -> torch.Tensor:
    """Random per-image translation (the crops' borders are background, so rolling is harmless)."""
    if max_shift == 0:
        return images
    shifts = torch.randint(-max_shift, max_shift + 1, (len(images), 2), generator=generator)
    return torch.stack([img.roll((int(dy), int(dx)), dims=(0, 1)) for img, (dy, dx) in zip(images, shifts,
                                                                                            strict=True)])


def positives(text_ids: torch.Tensor, object_ids: torch.Tensor, image_text_ids: torch.Tensor,
              image_object_ids: torch.Tensor) -> torch.Tensor:
    """Target distribution per text row over images: those of its object or of its very expression."""
    same = (object_ids[:, None] == image_object_ids[None, :]) | (text_ids[:, None] == image_text_ids[None, :])
    return same.float() / same.float().sum(dim=1, keepdim=True)


def contrastive_loss(text: torch.Tensor, images: torch.Tensor, scale: torch.Tensor, text_ids: torch.Tensor,
                     image_object_ids: torch.Tensor) -> torch.Tensor:
    """text [B, D] against images [B + K, D]: the first B are the texts' referents, the rest hard negatives."""
    batch = len(text)
    logits = scale.exp().clamp(max=100.0) * F.normalize(text, dim=-1) @ F.normalize(images, dim=-1).T
    image_text_ids = torch.cat([text_ids, text_ids.new_full((len(images) - batch,), -1)])
    object_ids = image_object_ids[:batch]
    text_to_image = positives(text_ids, object_ids, image_text_ids, image_object_ids)
    image_to_text = positives(text_ids, object_ids, text_ids, object_ids)
    loss_text = -(text_to_image * logits.log_softmax(dim=1)).sum(dim=1).mean()
    loss_image = -(image_to_text * logits[:, :batch].T.log_softmax(dim=1)).sum(dim=1).mean()
    return (loss_text + loss_image) / 2


def train_encoder(records: list[Record], images: np.ndarray, object_row: dict[str, int], config: ContrastiveConfig,
                  seed: int = 0, progress: bool = True) -> MiniLMCNNEncoder:
    """Train projection + CNN on (expression, referent view) pairs of labelled records; returned frozen."""
    torch.manual_seed(seed)
    generator = torch.Generator().manual_seed(seed)
    labelled = [r for r in records if r.ans is not None]
    annotations = sorted({r.annotation for r in labelled})
    text_row = {a: i for i, a in enumerate(annotations)}
    sentence = minilm_embeddings(annotations, progress=progress)
    referent = torch.tensor([object_row[r.objects[r.ans]] for r in labelled])
    distractor = torch.tensor([object_row[r.objects[1 - r.ans]] for r in labelled])
    text_index = torch.tensor([text_row[r.annotation] for r in labelled])
    all_images = torch.from_numpy(images)
    encoder = MiniLMCNNEncoder(config.resolution)
    scale = torch.nn.Parameter(torch.tensor(float(np.log(1 / 0.07))))
    optimiser = torch.optim.AdamW([*encoder.parameters(), scale], lr=config.lr, weight_decay=config.weight_decay)
    steps = config.epochs * ((len(labelled) + config.batch_size - 1) // config.batch_size)
    schedule = torch.optim.lr_scheduler.OneCycleLR(optimiser, max_lr=config.lr, total_steps=steps)
    bar = tqdm(total=steps, desc="contrastive encoder", disable=not progress)
    for _ in range(config.epochs):
        encoder.train()
        for rows in torch.randperm(len(labelled), generator=generator).split(config.batch_size):
            objects = torch.cat([referent[rows], distractor[rows]])
            views = torch.randint(NUM_VIEWS, (len(objects),), generator=generator)
            batch_images = shifted(all_images[objects, views], config.max_shift, generator)
            loss = contrastive_loss(encoder.project_text(sentence[text_index[rows]]), encoder.image_net(batch_images),
                                    scale, text_index[rows], objects)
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
