"""Soak: many requests through the real pipeline over scene swaps, with faults injected at random.

    .venv/bin/python benchmarks/soak.py [--requests 500] [--fault-rate 0.1] [--per-scene 10] [--seed 0]

Starts sim, segmenter and grounder; asks the /snare/ground action one request at a time; swaps the scene
every --per-scene requests (random primitive scenes, sometimes an empty table); during a request, with
probability --fault-rate, kills and restarts the segmenter or the sim, or stalls the sim (camera and arm)
with SIGSTOP for 2-8 s. Reports requests answered / sent, each status's count, the faults injected, and
each process's memory (RSS) after warm-up (--warm-up requests) and at the end; the grounder, never
restarted, should stay within 5%. The last line of stdout is the JSON of figures.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import random
import signal
import time
from pathlib import Path

import rclpy
from snare_msgs.msg import GroundingResult

from snare_ros.launcher import ProcessGroup, config_dir
from snare_ros.probe import PipelineClient
from snare_ros.referent import Status
from snare_ros.sim.scene import Scene, SceneObject

SHAPES = {"box": (0.06, 0.04, 0.12), "cylinder": (0.07, 0.07, 0.09), "sphere": (0.06, 0.06, 0.06)}
COLOURS = {"red": (0.8, 0.1, 0.1), "blue": (0.1, 0.2, 0.8), "green": (0.1, 0.7, 0.2), "yellow": (0.9, 0.8, 0.1)}
PLACES = ((0.45, -0.09), (0.45, 0.09), (0.58, 0.0))
FAULTS = ("kill_segmenter", "kill_sim", "stall_sim")
ANSWER_TIMEOUT = 240.0


def write_scenes(out: Path, count: int, rng: random.Random) -> list[tuple[str, list[str]]]:
    """Scene files of 0-3 primitives and the expressions that name them ("" is the empty table)."""
    scenes = []
    for k in range(count):
        n = rng.choice((0, 1, 2, 2, 3, 3))
        picks = [(rng.choice(sorted(COLOURS)), rng.choice(sorted(SHAPES))) for _ in range(n)]
        objects = tuple(SceneObject(f"{c}_{s}_{i}", x, y, rng.uniform(-3, 3), s, SHAPES[s], COLOURS[c])
                        for i, ((c, s), (x, y)) in enumerate(zip(picks, PLACES, strict=False)))
        path = out / f"scene_{k}.json"
        path.write_text(Scene(objects).to_json())
        texts = [f"the {c} {'can' if s == 'cylinder' else 'ball' if s == 'sphere' else s}" for c, s in picks]
        scenes.append((str(path), texts or ["the red box"]))
    return scenes


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


class Soak:
    def __init__(self, group: ProcessGroup, client: PipelineClient, sim_params: dict, rng: random.Random) -> None:
        self.group, self.client, self.sim_params, self.rng = group, client, sim_params, rng
        self.faults: collections.Counter[str] = collections.Counter()
        self.scene = ""

    def load_scene(self, scene: str) -> None:
        self.scene = scene
        self.client.load_scene(scene)

    def process(self, name: str):
        return next(n.process for n in reversed(self.group.processes) if n.name == name)

    def ask(self, text: str, fault: str | None) -> GroundingResult | None:
        """One request, with the fault injected while it runs; None when no answer came."""
        (handle,) = self.client.send(text)
        pending = handle.get_result_async()
        if fault is not None:
            self.client.spin_until(lambda: pending.done() or self.rng.random() < 0.05, 10, "a moment")
            self.inject(fault)
        try:
            self.client.spin_until(pending.done, ANSWER_TIMEOUT, "the answer")
        except TimeoutError:
            return None
        finally:
            if fault is not None:
                self.recover(fault)
        return pending.result().result.result

    def inject(self, fault: str) -> None:
        self.faults[fault] += 1
        if fault == "stall_sim":
            sim = self.process("sim")
            sim.send_signal(signal.SIGSTOP)
            time.sleep(self.rng.uniform(2.0, 8.0))
            sim.send_signal(signal.SIGCONT)
        else:
            self.process(fault.split("_")[1]).kill()

    def recover(self, fault: str) -> None:
        if fault == "stall_sim":
            return
        name = fault.split("_")[1]
        self.process(name).wait()
        count = len(self.client.truth)
        self.group.start(name, self.sim_params if name == "sim" else None)
        if name == "sim":
            self.client.spin_until(lambda: len(self.client.truth) > count, 120, "the restarted sim")
        self.load_scene(self.scene)  # which waits until the segmenter answers

    def memory(self) -> dict[str, tuple[int, float]]:
        return {name: (self.process(name).pid, rss_mb(self.process(name).pid)) for name in ("sim", "segmenter",
                                                                                           "grounder")}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--requests", type=int, default=500, help="requests to send (the size)")
    parser.add_argument("--fault-rate", type=float, default=0.1, help="share of requests with a fault injected")
    parser.add_argument("--per-scene", type=int, default=10, help="requests before the scene is swapped")
    parser.add_argument("--warm-up", type=int, default=20, help="requests before the first memory reading")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("outputs/soak"), help="scenes and node logs")
    args = parser.parse_args(argv)
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(101, 200)))
    rng = random.Random(args.seed)
    (args.out / "scenes").mkdir(parents=True, exist_ok=True)
    scenes = write_scenes(args.out / "scenes", max(1, args.requests // args.per_scene), rng)
    sim_params = {"real_time_factor": 4.0, "rate_hz": 5.0,
                  "scene_dirs": [str(config_dir() / "scenes"), str((args.out / "scenes").resolve())]}
    rclpy.init()
    statuses: collections.Counter[str] = collections.Counter()
    answered = 0
    start = time.monotonic()
    with ProcessGroup(args.out / "logs") as group:
        group.start("sim", sim_params)
        group.start("segmenter")
        group.start("grounder", {"view_timeout": 10.0, "move_timeout": 20.0})
        client = PipelineClient("soak")
        client.wait_ready()
        soak = Soak(group, client, sim_params, rng)
        warm = soak.memory()
        texts: list[str] = []
        for i in range(args.requests):
            if i % args.per_scene == 0:
                scene, texts = scenes[(i // args.per_scene) % len(scenes)]
                soak.load_scene(scene)
            if i == args.warm_up:
                warm = soak.memory()
            fault = rng.choice(FAULTS) if i >= args.warm_up and rng.random() < args.fault_rate else None
            result = soak.ask(rng.choice(texts), fault)
            if result is not None:
                answered += 1
                statuses[Status(result.status).name] += 1
            print(f"{i + 1}/{args.requests} {fault or '-':15} "
                  f"{Status(result.status).name if result else 'NO ANSWER'}", flush=True)
        end = soak.memory()
        client.close()
    rclpy.shutdown()
    memory = {name: {"warm_mb": round(warm[name][1], 1), "end_mb": round(end[name][1], 1),
                     "restarted": warm[name][0] != end[name][0],
                     "ratio": round(end[name][1] / warm[name][1], 3)} for name in end}
    print(json.dumps({"requests_sent": args.requests, "answered": answered,
                      "answered_ratio": answered / max(1, args.requests), "statuses": dict(statuses),
                      "faults": dict(soak.faults), "memory": memory, "wall_s": round(time.monotonic() - start, 1),
                      "fault_rate": args.fault_rate, "warm_up": args.warm_up, "seed": args.seed}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
