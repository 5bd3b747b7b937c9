"""One contact sheet per category: several objects by their 8 views, each labelled with its id and
its attributes' parts and colours, so that a person can check by eye that every object looks like
its category and that the attributes say what is drawn.

python -m snare_ros.dataset.simsnare.sheets --out docs/figures/categories [--seeds 6] [--tile 112]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from snare_ros.sim.objects import CATEGORIES, ObjectModel, build_object

from .render import ViewCamera, ViewRenderer

TEXT_H = 34
JPEG_QUALITY = 70
# The sheets' camera: the middle of the dataset's elevations, so parts on top and in front both show.
SHEET_CAMERA = ViewCamera(elevation_deg=40.0, distance=0.5)


def label_lines(model: ObjectModel) -> list[str]:
    """Id, main colour (covering the most surface), all colours and shape words; then each counted
    part with its count and colour, as the attributes say."""
    a = model.attributes
    parts = ", ".join(f"{n} {role} {a['part_colors'][role]}" for role, n in a["parts"].items())
    return [f"{model.object_id}  colour {a['color']}  all {'/'.join(a['colors'])}  shape: {', '.join(a['shape'])}",
            f"parts: {parts or 'none'}"]


def object_row(renderer: ViewRenderer, model: ObjectModel) -> np.ndarray:
    """The 8 views side by side (BGR) under a two-line label."""
    views = renderer.render(model, SHEET_CAMERA).crops
    strip = np.concatenate([cv2.cvtColor(v, cv2.COLOR_RGB2BGR) for v in views], axis=1)
    text = np.full((TEXT_H, strip.shape[1], 3), 255, np.uint8)
    for k, line in enumerate(label_lines(model)):
        cv2.putText(text, line, (4, 14 + 15 * k), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    return np.concatenate([text, strip], axis=0)


def write_sheet(renderer: ViewRenderer, category: str, seeds: range, out_dir: Path) -> Path:
    rows = [object_row(renderer, build_object(category, seed)) for seed in seeds]
    path = out_dir / f"{category}.jpg"
    cv2.imwrite(str(path), np.concatenate(rows, axis=0), [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    return path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/figures/categories"))
    parser.add_argument("--seeds", type=int, default=6, help="objects per category (seeds 0..n-1)")
    parser.add_argument("--tile", type=int, default=112, help="pixels per view")
    parser.add_argument("--categories", nargs="*", default=sorted(CATEGORIES))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    with ViewRenderer(args.tile) as renderer:
        for category in args.categories:
            print(write_sheet(renderer, category, range(args.seeds), args.out), flush=True)


if __name__ == "__main__":
    main()
