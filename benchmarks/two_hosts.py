"""Two hosts against one: per-request wall time and the bytes that cross the link.

    sudo .venv/bin/python benchmarks/two_hosts.py [--requests 8] [--seed 0] [--delay-ms 50] [--loss-percent 0.01]

Network namespaces stand in for the hosts (root only; snare_ros.netns). The same seeded expressions about
the two-blocks scene are asked from the robot side, one at a time, with the grounder first on the robot's
side (one host: shared memory between all nodes), then on the workstation's side of a veth pair (two hosts:
UDP), then across a shaped link (snare_ros.netns's relay: this machine's kernel has no netem), and across
the relay unshaped, its own baseline. Every set-up starts fresh and answers one warm-up request first.
Overhead is the paired mean wall-time difference over the one-host mean, with a 95% t-interval, and the
median paired difference over the one-host median. Bytes are
the link's counters (both directions) over the timed requests. The last line of stdout is the JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import time
from pathlib import Path

import numpy as np
from scipy import stats

from snare_ros.launcher import config_dir
from snare_ros.netns import Link, RelayLink, VethLink
from snare_ros.two_hosts import ask, host_group, start_robot, start_workstation

TWO_BLOCKS = str(config_dir() / "scenes" / "two_blocks.json")
EXPRESSIONS = {"the red box": "red_box", "the blue can": "blue_can", "the tall red block": "red_box",
               "the short blue cylinder": "blue_can", "the red one": "red_box", "the round blue thing": "blue_can"}
SIM = {"scene_file": TWO_BLOCKS, "real_time_factor": 4.0, "rate_hz": 5.0}
GROUNDER = {"view_timeout": 30.0}


def run_setup(link: Link, remote: bool, requests: list[str], log_dir: Path) -> dict:
    """Start the nodes (the grounder across the link when remote), ask, and sum up wall times and bytes."""
    with host_group(link, "robot", log_dir / "robot") as robot, \
            host_group(link, "workstation", log_dir / "workstation") as workstation:
        start_robot(robot, SIM)
        start_workstation(workstation if remote else robot, GROUNDER, remote)
        answers, marks = [], []
        for answer in ask(link, ["the red box", *requests], scene=TWO_BLOCKS):  # the first is a warm-up
            marks.append((time.monotonic(), link.bytes_crossed()))
            answers.append(answer)
        failed = robot.poll_failed() or workstation.poll_failed()
    timed, closing = answers[1:-1], answers[-1]
    (t0, b0), (t1, b1) = marks[0], marks[-2]
    return {"wall_s": [a["wall_s"] for a in timed], "correct": sum(a["chosen"] == EXPRESSIONS[a["expression"]]
                                                                    for a in timed),
            "answered_once": closing["answers"] == len(requests) + 1 == len(set(closing["request_ids"])),
            "node_exited": failed.name if failed else None,
            "link_bytes_per_request": round((b1 - b0) / len(timed)), "link_bytes_per_s": round((b1 - b0) / (t1 - t0))}


def overhead(base: dict, other: dict) -> dict:
    """Paired wall-time difference per request, as a share of the baseline's mean, with a 95% t-interval;
    and the median paired difference over the baseline's median (robust to one stalled request)."""
    a, b = np.array(base["wall_s"]), np.array(other["wall_s"])
    d = b - a
    half = float(stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / np.sqrt(len(d))) if len(d) > 1 else float("nan")
    mean, diff = float(a.mean()), float(d.mean())
    return {"overhead": round(diff / mean, 4),
            "overhead_ci95": [round((diff - half) / mean, 4), round((diff + half) / mean, 4)],
            "median_overhead": round(float(np.median(d) / np.median(a)), 4)}


def summary(setup: dict) -> dict:
    wall = np.array(setup.pop("wall_s"))
    return {"wall_s_mean": round(float(wall.mean()), 3), "wall_s_median": round(float(np.median(wall)), 3), **setup}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--requests", type=int, default=8, help="timed requests per set-up (the size)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--delay-ms", type=float, default=50.0, help="shaped link: delay each way")
    parser.add_argument("--loss-percent", type=float, default=0.01, help="shaped link: packet loss each way")
    parser.add_argument("--log-dir", type=Path, default=Path("outputs/two_hosts"))
    args = parser.parse_args()
    rng = random.Random(args.seed)
    requests = [rng.choice(sorted(EXPRESSIONS)) for _ in range(args.requests)]
    tag = f"snare{os.getpid()}"
    results = {}
    with VethLink(tag) as veth:
        results["one_host"] = run_setup(veth, False, requests, args.log_dir / "one_host")
        results["two_hosts"] = run_setup(veth, True, requests, args.log_dir / "two_hosts")
    with RelayLink(tag) as relay:
        results["two_hosts_relay_unshaped"] = run_setup(relay, True, requests, args.log_dir / "relay_unshaped")
    with RelayLink(tag, args.delay_ms, args.loss_percent) as shaped:
        results["two_hosts_shaped"] = run_setup(shaped, True, requests, args.log_dir / "two_hosts_shaped")
    figures = {"requests": args.requests, "seed": args.seed, "delay_ms_each_way": args.delay_ms,
               "loss_percent_each_way": args.loss_percent,
               "two_hosts_vs_one": overhead(results["one_host"], results["two_hosts"]),
               "shaped_vs_one": overhead(results["one_host"], results["two_hosts_shaped"]),
               "shaped_vs_relay_unshaped": overhead(results["two_hosts_relay_unshaped"], results["two_hosts_shaped"])}
    figures["goal_two_hosts_overhead_below_10_percent"] = figures["two_hosts_vs_one"]["overhead"] < 0.10
    figures.update({name: summary(setup) for name, setup in results.items()})
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
