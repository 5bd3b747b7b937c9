"""SimSNARE view rendering: the window renderer against rendering the robot camera's whole frame.

    .venv/bin/python benchmarks/simsnare_views.py [--objects 20]

Both give the same crops: the window is the part of the robot camera's image where the object
projects, off the centre as the camera aims beside the object, rendered through an off-centre frustum;
the window is faster. The last line of stdout is one JSON object: ms per object (8 views) for each,
their ratio, the mean absolute pixel difference between the two crops and the share of crop pixels
that differ at all (TinyRenderer may break depth ties between coincident faces differently).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from snare_ros.dataset.simsnare.render import ViewCamera, ViewRenderer
from snare_ros.sim.objects import CATEGORIES, build_object


def time_renders(renderer: ViewRenderer, models: list, cameras: list) -> tuple[float, list]:
    start = time.perf_counter()
    views = [renderer.render(m, c) for m, c in zip(models, cameras, strict=True)]
    return (time.perf_counter() - start) * 1000 / len(models), views


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--objects", type=int, default=20)
    args = parser.parse_args()
    categories = sorted(CATEGORIES)
    models = [build_object(categories[i % len(categories)], i) for i in range(args.objects)]
    cameras = [ViewCamera.draw(np.random.default_rng(i)) for i in range(args.objects)]
    with ViewRenderer() as window, ViewRenderer(full_frame=True) as full:
        window_ms, window_views = time_renders(window, models, cameras)
        full_ms, full_views = time_renders(full, models, cameras)
    pairs = [(a.astype(int), b.astype(int)) for w, f in zip(window_views, full_views, strict=True)
             for a, b in zip(w.crops, f.crops, strict=True)]
    difference = np.mean([np.abs(a - b).mean() for a, b in pairs])
    differing = np.mean([(a != b).any(axis=-1).mean() for a, b in pairs])
    print(json.dumps({"objects": args.objects, "window_ms_per_object": round(window_ms, 1),
                      "full_frame_ms_per_object": round(full_ms, 1), "speedup": round(full_ms / window_ms, 2),
                      "mean_abs_pixel_difference": round(float(difference), 3),
                      "differing_pixel_share": round(float(differing), 6)}))


if __name__ == "__main__":
    main()
