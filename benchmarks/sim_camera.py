"""Camera publish rate against raw rendering, image transport latency, and vantage-point moves.

    .venv/bin/python benchmarks/sim_camera.py [--seconds 10] [--moves 6]

The last line of stdout is one JSON object of the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import time

import numpy as np
import rclpy
from rclpy.action import ActionClient
from sensor_msgs.msg import Image
from snare_msgs.action import MoveToVantage

from snare_ros import qos
from snare_ros.launcher import ProcessGroup, config_dir
from snare_ros.probe import Probe
from snare_ros.ros_io import stamp_seconds
from snare_ros.sim.camera import CameraSpec
from snare_ros.sim.scene import Scene
from snare_ros.sim.world import DEFAULT_VANTAGES, SimWorld

SCENE = config_dir() / "scenes" / "two_blocks.json"


def raw_render_rate(width: int, height: int, seconds: float) -> float:
    world = SimWorld()
    world.load_scene(Scene.load(SCENE))
    world.move_camera(world.vantage_pose("initial"))  # where the sim's camera starts: the cost depends on the view
    spec = CameraSpec(width=width, height=height)
    frames, start = 0, time.monotonic()
    while time.monotonic() - start < seconds:
        world.capture(spec)
        frames += 1
    world.close()
    return frames / (time.monotonic() - start)


def published_rate_and_latency(width: int, height: int, seconds: float) -> tuple[float, list[float], list[float]]:
    """Frames per second received in this process from the sim process, publish-to-receive latencies (ms)
    and how long each frame took the camera node to render and publish (capture stamp to publish, s)."""
    with ProcessGroup() as group:
        group.start("sim", {"scene_file": str(SCENE), "rate_hz": 120.0, "width": width, "height": height})
        probe = Probe("bench_camera")
        arrivals: list[tuple[float, float, float]] = []  # received, published, captured

        def on_image(msg: Image, info: dict) -> None:
            arrivals.append((info["received_timestamp"] * 1e-9, info["source_timestamp"] * 1e-9,
                             stamp_seconds(msg.header.stamp)))

        probe.node.create_subscription(Image, "/wrist_camera/color/image_raw", on_image, qos.SENSOR)
        probe.spin_until(lambda: len(arrivals) >= 3, 60, "the first frames")
        arrivals.clear()
        start = time.monotonic()
        probe.spin_until(lambda: time.monotonic() - start > seconds, seconds + 5, "the measurement window")
        probe.close()
    rate = (len(arrivals) - 1) / (arrivals[-1][0] - arrivals[0][0])
    return (rate, [(recv - sent) * 1000 for recv, sent, _ in arrivals],
            [sent - captured for _, sent, captured in arrivals])


def vantage_moves(count: int) -> dict:
    with ProcessGroup() as group:
        group.start("sim", {"scene_file": str(SCENE), "rate_hz": 2.0})
        probe = Probe("bench_arm")
        client = ActionClient(probe.node, MoveToVantage, "/arm/move_to_vantage")
        assert client.wait_for_server(timeout_sec=30)
        names = list(DEFAULT_VANTAGES)
        rng = random.Random(0)
        walls, sims = [], []
        previous = "initial"
        for _ in range(count):
            name = rng.choice([n for n in names if n != previous])
            start = time.monotonic()
            handle = probe.wait_future(client.send_goal_async(MoveToVantage.Goal(vantage=name)), 10, "accept")
            result = probe.wait_future(handle.get_result_async(), 60, "move").result
            walls.append(time.monotonic() - start)
            if not result.success:
                raise RuntimeError(result.message)
            previous = name
        probe.close()
    # The simulated duration of each move is the motion's planned length, measured in the library:
    world = SimWorld()
    world.load_scene(Scene.load(SCENE))
    previous = "initial"
    for _ in range(count):
        name = rng.choice([n for n in names if n != previous])
        sims.append(world.move_camera(world.vantage_pose(name)).sim_seconds)
        previous = name
    world.close()
    return {"moves": count, "wall_s_mean": float(np.mean(walls)), "sim_s_mean": float(np.mean(sims))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="length of each rate measurement")
    parser.add_argument("--moves", type=int, default=6, help="number of vantage-point moves")
    args = parser.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(101, 200)))
    os.environ.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(config_dir() / "fastdds.xml"))
    rclpy.init()
    figures: dict = {}
    for width, height in ((640, 480), (320, 240)):
        before = raw_render_rate(width, height, args.seconds / 2)
        published, latencies, renders = published_rate_and_latency(width, height, args.seconds)
        raw = (before + raw_render_rate(width, height, args.seconds / 2)) / 2  # brackets the noisy machine
        key = f"{width}x{height}"
        # The camera's duty cycle: frames per second times its own render time, in the sim process at the
        # same moment; 1.0 is rendering back to back. The ratio to this process's raw rate is noisier.
        figures[key] = {"raw_render_hz": raw, "published_hz": published, "rate_ratio": published / raw,
                        "node_render_hz": 1.0 / float(np.mean(renders)),
                        "rate_ratio_same_process": published * float(np.mean(renders)),
                        "latency_ms_p50": float(np.percentile(latencies, 50)),
                        "latency_ms_p95": float(np.percentile(latencies, 95))}
        print(key, figures[key], flush=True)
    figures["vantage_move"] = vantage_moves(args.moves)
    rclpy.shutdown()
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
