"""A checkpoint on the same records with their objects seen from another camera: do the heads read the objects,
or the views they were judged on?

    .venv/bin/python benchmarks/view_redraw.py [--checkpoint PATH] [--dataset data/simsnare] [--fold test]
        [--camera-seed 7] [--heads zero-shot,match,lagor] [--views one] [--out DIR]

SimSNARE draws one camera per object (render.ViewCamera.draw: 35-82 degrees up, 0.4-0.55 m away) and checks each
expression's claims against the 8 views that camera gives. This renders the fold's objects again with the same
renderer and a camera drawn afresh from the same distribution (seeded by --camera-seed and the object), into
--out (data/redraw/<dataset>-<fold>-camera<seed>/) beside copies of the dataset's files, and answers the same records
from both view sets with the same heads, paired by record (benchmarks/checkpoints.py's figures: mean per-record
difference in points, 95% interval, paired t-test, flips), on all, visual and blind records, the phenomena, and
the blind records by the kind of claim their expression makes ({fold}_claims.json). An expression that is true
of its objects holds from any camera: a head that loses on the redrawn views read something of the first
camera, and the robot (another camera again) loses the same. The last line of stdout is the JSON of figures.
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path

import cv2
import numpy as np
from checkpoints import checkpoint_scores, groups, paired
from tqdm import tqdm

from snare_ros.dataset.simsnare.generate import object_rng
from snare_ros.dataset.simsnare.render import ViewCamera, ViewRenderer
from snare_ros.dataset.snare_format import load_records, view_key
from snare_ros.models.grounding import DEFAULT_CHECKPOINT
from snare_ros.sim.objects.catalogue import load_object

REDRAW_ROOT = Path("data/redraw")


def redrawn_camera(object_id: str, camera_seed: int) -> ViewCamera:
    return ViewCamera.draw(object_rng(camera_seed, object_id, "redraw"))


def redraw(dataset: Path, fold: str, camera_seed: int, out: Path) -> Path:
    """out: copies of the dataset's files and the fold's objects' views from the redrawn cameras."""
    objects = sorted({o for r in load_records(dataset / f"{fold}.json") for o in r.objects})
    views = out / "views"
    views.mkdir(parents=True, exist_ok=True)
    for source in dataset.iterdir():
        if source.is_file():
            shutil.copyfile(source, out / source.name)
    with ViewRenderer() as renderer:
        for object_id in tqdm(objects, desc=f"redrawing {fold}", unit="object"):
            crops = renderer.render(load_object(dataset, object_id), redrawn_camera(object_id, camera_seed)).crops
            for i, crop in enumerate(crops):
                cv2.imwrite(str(views / f"{view_key(object_id, i)}.png"), crop[..., ::-1])
    return out


def claim_kinds(dataset: Path, fold: str) -> list[set[str]]:
    """Per record of the fold, the kinds of claim its expression makes."""
    return [{c["kind"] for c in claims} for claims in json.loads((dataset / f"{fold}_claims.json").read_text())]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", type=Path, default=DEFAULT_CHECKPOINT)
    parser.add_argument("--dataset", type=Path, default=Path("data/simsnare"))
    parser.add_argument("--fold", choices=("train", "val", "test"), default="test")
    parser.add_argument("--camera-seed", type=int, default=7)
    parser.add_argument("--heads", default="zero-shot,match,lagor")
    parser.add_argument("--views", choices=("one", "two", "all"), default="one")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="where the redrawn dataset goes")
    args = parser.parse_args()
    start = time.monotonic()
    heads = args.heads.split(",")
    out = redraw(args.dataset, args.fold, args.camera_seed,
                 args.out or REDRAW_ROOT / f"{args.dataset.resolve().name}-{args.fold}-camera{args.camera_seed}")
    records, first = checkpoint_scores(args.checkpoint, args.dataset, [args.fold], heads, args.seed, None,
                                       view_set=args.views)
    _, second = checkpoint_scores(args.checkpoint, out, [args.fold], heads, args.seed, None, view_set=args.views)
    masks = groups(records[args.fold])
    kinds = claim_kinds(args.dataset, args.fold)
    for kind in sorted(set().union(*kinds)):
        mask = np.array([kind in k for k in kinds]) & ~records[args.fold]["visual"]
        if mask.any():
            masks[f"blind, {kind}"] = mask
    figures: dict = {}
    for head in heads:
        for group, mask in masks.items():
            figures.setdefault(head, {})[group] = result = paired(first[head][args.fold][mask],
                                                                  second[head][args.fold][mask])
            print(f"| {head} | {group} | {result['n']} | {result['baseline']:.1f} | {result['candidate']:.1f} | "
                  f"{result['difference']:+.1f} {result['interval']} | {result['p']:.2g} |", flush=True)
    print(json.dumps({"checkpoint": str(args.checkpoint), "dataset": str(args.dataset), "fold": args.fold,
                      "camera_seed": args.camera_seed, "views": args.views, "seed": args.seed,
                      "redrawn": str(out), "wall_s": round(time.monotonic() - start), "figures": figures}))


if __name__ == "__main__":
    main()
