"""CLI: python -m snare_ros.dataset.simsnare [--preset tiny|medium|default] [--out DIR] [--seed N]
[--grow-from SMALLER_DIR]."""

from __future__ import annotations

import argparse
import json

import cv2

from .generate import PRESETS, generate
from .report import format_summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--preset", choices=sorted(PRESETS), default="default")
    parser.add_argument("--out", default="data/simsnare")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--image-size", type=int, default=224)
    parser.add_argument("--grow-from", help="a dataset of a smaller preset whose renders to reuse")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    summary = generate(args.out, PRESETS[args.preset], args.seed, args.image_size, grow_from=args.grow_from)
    print(format_summary(summary))
    print(f"{summary['bytes_on_disk'] / 2**20:.1f} MiB on disk, {summary['seconds']:.0f} s")
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
