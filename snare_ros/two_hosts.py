"""The pipeline split over two hosts: sim and segmenter on the robot's computer, the grounder on a
workstation, discovering each other over the network. Used by the two-host test and benchmark with
two network namespaces (snare_ros.netns) standing in for the two machines; README "Two hosts" is the
recipe for real ones.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

from snare_ros.launcher import ProcessGroup, node_env
from snare_ros.netns import ADDRESSES, HOSTS, Link

# The grounder takes raw colour frames only to draw its debug image; remapped away, they stay on the robot.
ROBOT_FRAMES_STAY = {"/wrist_camera/color/image_raw": "/robot_only/wrist_camera/color/image_raw"}


def start_robot(group: ProcessGroup, sim_params: dict) -> None:
    group.start("sim", sim_params)
    group.start("segmenter")


def start_workstation(group: ProcessGroup, grounder_params: dict, remote: bool) -> None:
    group.start("grounder", grounder_params, remaps=ROBOT_FRAMES_STAY if remote else None)


def discovery(host: str, static_peers: bool) -> dict[str, str]:
    """Environment that discovers the other host: by multicast to the subnet, and on networks without
    multicast by naming it (with the range at LOCALHOST, requests crossed but no segmented view did)."""
    subnet = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}
    if static_peers:
        return {**subnet, "ROS_STATIC_PEERS": ADDRESSES[next(h for h in HOSTS if h != host)]}
    return subnet


def host_group(link: Link, host: str, log_dir: Path | None, static_peers: bool = False) -> ProcessGroup:
    """Node processes run on one side of the link, discovering across it."""
    return ProcessGroup(log_dir, prefix=link.prefix(host), env=discovery(host, static_peers))


def ask(link: Link, expressions: list[str], scene: str | None = None,
        static_peers: bool = False) -> Iterator[dict]:
    """Run snare_ros.ask on the robot side; yield its answers (dicts) as they come, then its closing count."""
    cmd = [*link.prefix("robot"), sys.executable, "-m", "snare_ros.ask", *expressions]
    if scene:
        cmd += ["--scene", scene]
    env = {**node_env(), **discovery("robot", static_peers)}
    with tempfile.TemporaryFile("w+") as errors, subprocess.Popen(
            cmd, env=env, stdout=subprocess.PIPE, stderr=errors, text=True) as proc:
        for line in proc.stdout:
            if line.startswith("{"):
                yield json.loads(line)
        if proc.wait() != 0:
            errors.seek(0)
            raise RuntimeError(f"snare_ros.ask exited {proc.returncode}: {errors.read()[-3000:]}")
