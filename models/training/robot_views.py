"""Heads for the views the robot gives them: trained heads fine-tuned on the wrist camera's own crops.

The heads learn from SimSNARE's renders, one object alone in a clean frame. The grounder gives them the
segmenter's crops from the Panda's wrist camera, two objects on a table, from the initial vantage and then a
second one, and on those crops blind expressions are near chance (benchmarks/vantages.py). This module sets a
fold's objects out on the robot's table as the robot benchmarks do (sim.tabletop: pairs at random
orientations), looks from every vantage the grounder may take, keeps the segmenter's crop of each object, and
fine-tunes each trained head's referent scorer on them with the views the grounder pools: the initial view
and one second vantage of the same placement. The encoder stays frozen (zero-shot stays a real zero-shot) and
so does LaGOR's view estimator (its labels are the dataset's 8 azimuths, which a robot view has not).

    python -m snare_ros.models.training.robot_views render --dataset data/simsnare --fold train --out data/robot_views
    python -m snare_ros.models.training.robot_views finetune --views data/robot_views --dataset data/simsnare \
        --checkpoint models/checkpoints/default.pt --out robot.pt
"""

from __future__ import annotations

import argparse
import copy
import multiprocessing
import random
import sys
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F  # noqa: N812
from torch import nn
from tqdm import tqdm

from snare_ros.dataset.snare_format import Record, load_records
from snare_ros.perception import Segmenter, SegmenterConfig
from snare_ros.referent import SECOND_VANTAGES
from snare_ros.robots.sim_robot import SimRobot
from snare_ros.sim.tabletop import load_tabletop
from snare_ros.sim.world import SimWorld

from ..checkpoint import load_module_weights, read_checkpoint, save_checkpoint
from ..encoders import Encoder, resize_crops
from ..grounding import build_encoder, load_head
from ..heads import MatchHead
from .features import FeatureFold, indexed_fold

VANTAGES = ("initial", *SECOND_VANTAGES)
SAME_OBJECT_M = 0.085  # a segmented object nearer (x, y) a placed object's centre than half their spacing is its
CROP_SIZE = 64  # the default encoder's resolution; crops are stored at it (CLIP would need its own render)
CROPS_FILE, INDEX_FILE = "crops.npz", "objects.txt"


@dataclass(frozen=True)
class RobotViews:
    """Crops [O, P, V, S, S, 3] uint8 of each object in P placements from the V vantages; seen [O, P, V]."""

    objects: list[str]
    crops: np.ndarray
    seen: np.ndarray

    def save(self, out: Path) -> None:
        out.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(out / CROPS_FILE, crops=self.crops, seen=self.seen)
        (out / INDEX_FILE).write_text("\n".join(self.objects) + "\n")

    @classmethod
    def load(cls, folder: Path) -> RobotViews:
        try:
            arrays = np.load(folder / CROPS_FILE)
            objects = (folder / INDEX_FILE).read_text().split()
            crops, seen = arrays["crops"], arrays["seen"]
        except (OSError, KeyError, ValueError) as err:
            raise ValueError(f"{folder}: not a robot-view folder written by `render` ({err})") from err
        if crops.shape[:3] != seen.shape or len(objects) != seen.shape[0]:
            raise ValueError(f"{folder}: crops {crops.shape}, seen {seen.shape} and {len(objects)} objects disagree")
        return cls(objects, crops, seen)

    @cached_property
    def usable_objects(self) -> frozenset[str]:
        """The objects seen as the grounder sees them (usable) in some placement."""
        return frozenset(o for o, ok in zip(self.objects, usable(self.seen).any(-1), strict=True) if ok)

    def covers(self, record: Record) -> bool:
        return set(record.objects) <= self.usable_objects


def fold_records(dataset: Path, fold: str) -> list[Record]:
    """The fold's two-object records (the robot's table holds two)."""
    return [r for r in load_records(dataset / f"{fold}.json") if len(r.objects) == 2]


def placements(objects: list[str], passes: int, seed: int) -> list[tuple[int, tuple[str, ...]]]:
    """(pass, objects on the table): each pass shuffles the objects and pairs them off (an odd one stands alone)."""
    out = []
    for placement in range(passes):
        order = sorted(objects)
        random.Random(f"{seed}|{placement}").shuffle(order)
        out += [(placement, tuple(order[i:i + 2])) for i in range(0, len(order), 2)]
    return out


_worker: dict = {}  # a render process's own simulator and robot (Pool initializer)


def _start_worker(upright_crops: bool) -> None:
    world = SimWorld()
    _worker.update(world=world, robot=SimRobot(world, Segmenter(SegmenterConfig(upright_crops=upright_crops))))


def look_everywhere(job: tuple[Path, int, int, tuple[str, ...]]) -> tuple[int, tuple[str, ...], dict]:
    """Place the objects and look from every vantage: {(object, vantage index): crop}; the largest segmented
    object near a placed one is its crop, a vantage the arm cannot reach or an object not segmented is left out."""
    dataset, seed, placement, objects = job
    world, robot = _worker["world"], _worker["robot"]
    load_tabletop(world, objects, random.Random(f"{seed}|{placement}|{'|'.join(objects)}"), dataset)
    robot.new_scene()
    centres = {t["name"]: np.array(t["position"][:2]) for t in world.ground_truth()}
    crops, areas = {}, {}
    for v, vantage in enumerate(VANTAGES):
        if not robot.move(vantage):
            continue
        for seen in robot.look():
            distance, name = min((float(np.linalg.norm(c - np.array(seen.position[:2]))), n)
                                 for n, c in centres.items())
            area = seen.box[2] * seen.box[3]  # (x, y, width, height)
            if distance <= SAME_OBJECT_M and area > areas.get((name, v), -1):
                crops[name, v], areas[name, v] = resize_crops([seen.crop], CROP_SIZE)[0], area
    return placement, objects, crops


def render(dataset: Path, fold: str, passes: int, seed: int, jobs: int, upright_crops: bool = False) -> RobotViews:
    """Every object of the fold's records in `passes` placements, from every vantage (progress bar); the
    segmenter's crops as the wrist camera sees them (its default) or upright."""
    objects = sorted({o for r in fold_records(dataset, fold) for o in r.objects})
    row = {o: i for i, o in enumerate(objects)}
    crops = np.zeros((len(objects), passes, len(VANTAGES), CROP_SIZE, CROP_SIZE, 3), np.uint8)
    seen = np.zeros(crops.shape[:3], bool)
    work = [(dataset, seed, placement, pair) for placement, pair in placements(objects, passes, seed)]
    with multiprocessing.get_context("spawn").Pool(jobs, initializer=_start_worker, initargs=(upright_crops,)) as pool:
        for placement, _, found in tqdm(pool.imap_unordered(look_everywhere, work), total=len(work),
                                        desc=f"robot views of {fold}", unit="placement"):
            for (name, v), crop in found.items():
                crops[row[name], placement, v], seen[row[name], placement, v] = crop, True
    return RobotViews(objects, crops, seen)


@dataclass(frozen=True)
class RobotFold:
    """A fold's records over robot-view features: fold.object_views is [O, P * V, D]; seen [O, P, V]."""

    fold: FeatureFold
    seen: torch.Tensor


def usable(seen: np.ndarray | torch.Tensor) -> np.ndarray | torch.Tensor:
    """[O, P, V] -> [O, P] (numpy or torch): placements with the initial view and at least one second vantage
    seen, the two views the grounder pools."""
    return seen[:, :, 0] & seen[:, :, 1:].any(-1)


def robot_fold(views: RobotViews, records: list[Record], encoder: Encoder) -> RobotFold:
    """The records whose objects were all seen as the grounder sees them (usable), their crops and texts encoded
    with the checkpoint's (frozen) encoder."""
    records = [r for r in records if views.covers(r)]
    objects = sorted({o for r in records for o in r.objects})
    rows = [views.objects.index(o) for o in objects]
    flat = views.crops[rows].reshape(-1, *views.crops.shape[3:])
    features = np.concatenate([encoder.encode_images(list(flat[i:i + 512])) for i in range(0, len(flat), 512)])
    annotations = sorted({r.annotation for r in records})
    fold = indexed_fold(records, objects, features.reshape(len(objects), -1, features.shape[-1]), annotations,
                        encoder.encode_text(annotations))
    return RobotFold(fold, torch.from_numpy(views.seen[rows]))


def grounder_views(seen: torch.Tensor, objects: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """[B, M, 2] indices into P * V slots: per candidate one of its usable placements, its initial view and one
    second vantage seen there, drawn at random."""
    count = seen.shape[2]
    out = torch.zeros((*objects.shape, 2), dtype=torch.long)
    for b, m in np.ndindex(*objects.shape):
        sight = seen[objects[b, m]]
        placements_ok = torch.nonzero(usable(sight[None])[0])[:, 0]
        placement = int(placements_ok[torch.randint(len(placements_ok), (1,), generator=generator)])
        seconds = torch.nonzero(sight[placement, 1:])[:, 0] + 1
        second = int(seconds[torch.randint(len(seconds), (1,), generator=generator)])
        out[b, m] = torch.tensor([placement * count, placement * count + second])
    return out


@torch.no_grad()
def record_accuracy(head: nn.Module, data: RobotFold, views: int, draws: int = 4, seed: int = 0) -> np.ndarray:
    """[R] each record's share right with the grounder's views (one: the initial view; two: it and a second
    vantage) over `draws` seeded draws of placement and vantage; the same draws for any head."""
    head.eval()
    fold, rows, hits = data.fold, torch.arange(len(data.fold)), []
    for draw in range(draws):
        chosen = grounder_views(data.seen, fold.object_index, torch.Generator().manual_seed(1000 * seed + draw))
        text, feats = fold.batch(rows, chosen[..., :views])
        hits.append(head(text, feats).argmax(-1) == fold.labels)
    return torch.stack(hits).float().mean(0).numpy()


def robot_accuracy(head: nn.Module, data: RobotFold, views: int) -> float:
    """% right over the records, record_accuracy's draws."""
    return float(100.0 * record_accuracy(head, data, views).mean())


def finetune(head: MatchHead, train: RobotFold, val: RobotFold, epochs: int, lr: float, seed: int,
             label_smoothing: float = 0.1, batch_size: int = 64) -> tuple[MatchHead, dict]:
    """Fine-tune the head's referent scorer on two robot views per candidate; the epoch with the best robot-val
    accuracy (two views) is kept, epoch 0 (the head as it came) included."""
    torch.manual_seed(seed)
    head = copy.deepcopy(head)
    optimiser = torch.optim.Adam(head.scorer.parameters(), lr=lr)
    generator = torch.Generator().manual_seed(seed)
    history = [robot_accuracy(head, val, 2)]
    best = (0, copy.deepcopy(head.state_dict()))
    for epoch in tqdm(range(1, epochs + 1), desc=f"fine-tuning {head.kind}", unit="epoch"):
        head.train()
        for rows in torch.randperm(len(train.fold), generator=generator).split(batch_size):
            text, feats = train.fold.batch(rows, grounder_views(train.seen, train.fold.object_index[rows], generator))
            loss = F.cross_entropy(head(text, feats), train.fold.labels[rows], label_smoothing=label_smoothing)
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
        history.append(robot_accuracy(head, val, 2))
        if history[-1] > history[best[0]]:
            best = (epoch, copy.deepcopy(head.state_dict()))
    head.load_state_dict(best[1])
    return head.eval(), {"best_epoch": best[0], "robot_val_two_views": history, "lr": lr, "epochs": epochs,
                         "seed": seed, "train_records": len(train.fold), "val_records": len(val.fold)}


def read_with_encoder(checkpoint: Path) -> tuple[dict, dict[str, torch.Tensor], Encoder]:
    """(meta, tensors, the checkpoint's encoder with its weights)."""
    meta, tensors = read_checkpoint(checkpoint)
    encoder = build_encoder(meta.get("encoder", {}), checkpoint)
    if isinstance(encoder, nn.Module):
        load_module_weights(checkpoint, encoder, "encoder", tensors)
    return meta, tensors, encoder


def finetune_checkpoint(checkpoint: Path, train_views: RobotViews, val_views: RobotViews, dataset: Path,
                        out: Path, epochs: int, lr: float, seed: int, command: str) -> dict:
    """The checkpoint with each trained head's scorer fine-tuned on robot views; what was measured, per head."""
    meta, tensors, encoder = read_with_encoder(checkpoint)
    modules: dict[str, nn.Module] = {"encoder": encoder} if isinstance(encoder, nn.Module) else {}
    train = robot_fold(train_views, fold_records(dataset, "train"), encoder)
    val = robot_fold(val_views, fold_records(dataset, "val"), encoder)
    report = {}
    for kind in meta["heads"]:
        head = load_head(checkpoint, kind, meta, tensors)
        if isinstance(head, MatchHead):
            before = {n: robot_accuracy(head, val, n) for n in (1, 2)}
            head, measured = finetune(head, train, val, epochs, lr, seed)
            measured |= {"robot_val_before": before, "robot_val_after": {n: robot_accuracy(head, val, n)
                                                                         for n in (1, 2)}}
            meta["heads"][kind]["robot_finetune"] = report[kind] = measured
        if list(head.parameters()):
            modules[f"heads.{kind}"] = head
    meta["robot_finetune"] = {"from": str(checkpoint), "command": command}
    save_checkpoint(out, meta, modules)
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    draw = sub.add_parser("render", help="set a fold's objects out on the robot's table and keep their crops")
    draw.add_argument("--dataset", type=Path, default=Path("data/simsnare"))
    draw.add_argument("--fold", choices=("train", "val", "test"), default="train")
    draw.add_argument("--passes", type=int, default=2, help="placements of every object")
    draw.add_argument("--seed", type=int, default=0)
    draw.add_argument("--jobs", type=int, default=2, help="simulator processes")
    draw.add_argument("--out", type=Path, required=True)
    draw.add_argument("--upright-crops", action=argparse.BooleanOptionalAction, default=False,
                      help="the segmenter's upright_crops (default: off, as the wrist camera sees them)")
    tune = sub.add_parser("finetune", help="fine-tune a checkpoint's heads on rendered robot views")
    tune.add_argument("--views", type=Path, required=True, help="folder of `render` (train fold); VIEWS_val beside it")
    tune.add_argument("--dataset", type=Path, default=Path("data/simsnare"))
    tune.add_argument("--checkpoint", type=Path, default=Path("models/checkpoints/default.pt"))
    tune.add_argument("--epochs", type=int, default=10)
    tune.add_argument("--lr", type=float, default=1e-4)
    tune.add_argument("--seed", type=int, default=0)
    tune.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    if args.command == "render":
        render(args.dataset, args.fold, args.passes, args.seed, args.jobs, args.upright_crops).save(args.out)
        return 0
    val_folder = args.views.with_name(args.views.name + "_val")
    report = finetune_checkpoint(args.checkpoint, RobotViews.load(args.views), RobotViews.load(val_folder),
                                 args.dataset, args.out, args.epochs, args.lr, args.seed, " ".join(sys.argv))
    for kind, measured in report.items():
        print(f"{kind}: robot val one / two views {measured['robot_val_before']} -> {measured['robot_val_after']}, "
              f"best epoch {measured['best_epoch']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
