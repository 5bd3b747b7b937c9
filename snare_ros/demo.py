"""The simulated demo (`./run.sh demo`): the camera and the arm, until the grounder lands.

Starts the sim executable, moves the wrist camera through every vantage point with the action, and
saves what the camera sees from each to outputs/demo/.
"""

from __future__ import annotations

import argparse
import os
import random
import time
from pathlib import Path

import cv2
import rclpy
from rclpy.action import ActionClient
from sensor_msgs.msg import Image
from snare_msgs.action import MoveToVantage

from snare_ros import qos
from snare_ros.launcher import ProcessGroup, config_dir
from snare_ros.probe import Probe
from snare_ros.ros_io import image_to_numpy
from snare_ros.sim.world import DEFAULT_VANTAGES


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("outputs/demo"), help="where images and logs go")
    args = parser.parse_args(argv)
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(101, 200)))
    args.out.mkdir(parents=True, exist_ok=True)
    rclpy.init()
    with ProcessGroup(args.out / "logs") as group:
        group.start("sim", {"scene_file": str(config_dir() / "scenes" / "two_blocks.json")})
        probe = Probe("demo")
        frames = probe.subscribe(Image, "/wrist_camera/color/image_raw", qos.SENSOR)
        arm = ActionClient(probe.node, MoveToVantage, "/arm/move_to_vantage")
        probe.spin_until(lambda: arm.server_is_ready() and frames, 60, "the simulator")
        for name in DEFAULT_VANTAGES:
            start = time.monotonic()
            handle = probe.wait_future(arm.send_goal_async(MoveToVantage.Goal(vantage=name)), 10, "acceptance")
            result = probe.wait_future(handle.get_result_async(), 60, f"the move to {name}").result
            seen = len(frames)
            probe.spin_until(lambda seen=seen: len(frames) > seen + 1, 30, "a fresh frame")
            path = args.out / f"view_{name}.png"
            cv2.imwrite(str(path), cv2.cvtColor(image_to_numpy(frames[-1]), cv2.COLOR_RGB2BGR))
            print(f"{name:>11}: {result.message} in {time.monotonic() - start:.1f} s -> {path}", flush=True)
        probe.close()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
