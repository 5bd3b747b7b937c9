"""The package's executables by name: setup.py makes console scripts of them, the launcher starts them.

setup.py reads this file before the package is installed, so it imports nothing of the project at load.
`python -m snare_ros.executables NAME [args]` runs one as its console script would.
"""

from __future__ import annotations

import sys
from importlib import import_module

NODES = {  # executables that bring up nodes (the launcher starts these)
    "sim": "snare_ros.bringup:sim_main",
    "camera": "snare_ros.bringup:camera_main",
    "arm": "snare_ros.bringup:arm_main",
    "segmenter": "snare_ros.segmenter_node:main",
    "grounder": "snare_ros.grounder_node:main",
}
ENTRY_POINTS = {**NODES, "launch_pipeline": "snare_ros.launcher:main"}


def main(argv: list[str] | None = None) -> int:
    name, *rest = (sys.argv[1:] if argv is None else argv) or [""]
    if name not in ENTRY_POINTS:
        raise SystemExit(f"usage: python -m snare_ros.executables NAME [args], NAME one of {', '.join(ENTRY_POINTS)}")
    module, function = ENTRY_POINTS[name].split(":")
    sys.argv = [name, *rest]  # what the console script's main sees (rclpy reads its --ros-args there)
    return getattr(import_module(module), function)()


if __name__ == "__main__":
    sys.exit(main())
