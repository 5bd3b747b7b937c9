"""Start the pipeline's node processes without ros2 launch (not on PyPI); launch/pipeline.launch.py does
the same on a ROS install. Each node runs in its own process with its parameter file from config/."""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from snare_ros.executables import NODES

PIPELINE = ("sim", "segmenter", "grounder")
# An executable's parameter file is config/<name>.yaml, but for these: sim.yaml holds every bring-up node's.
PARAMETER_FILES = {"camera": "sim.yaml", "arm": "sim.yaml"}


def config_dir() -> Path:
    """config/ of the source checkout when running from one, else the installed share/snare_ros/config."""
    checkout = Path(__file__).resolve().parent.parent / "config"
    if checkout.is_dir():
        return checkout
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("snare_ros")) / "config"


def node_env() -> dict[str, str]:
    """The environment for node processes: shared-memory transport for images, no network discovery."""
    env = dict(os.environ)
    env.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(config_dir() / "fastdds.xml"))
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("HF_HUB_OFFLINE", "1")
    env.setdefault("PYTHONUNBUFFERED", "1")
    env.setdefault("RCUTILS_LOGGING_BUFFERED_STREAM", "0")  # node logs reach their files at once
    env.setdefault("PYTHONFAULTHANDLER", "1")  # a node that dies of a signal leaves its Python stacks in its log
    return env


@dataclass
class NodeProcess:
    name: str
    process: subprocess.Popen
    log: Path | None = None


@dataclass
class ProcessGroup:
    """Node processes started together and stopped together (SIGINT, then SIGKILL after a grace period)."""

    log_dir: Path | None = None
    processes: list[NodeProcess] = field(default_factory=list)
    prefix: tuple[str, ...] = ()  # e.g. ("ip", "netns", "exec", name): run the nodes in another network namespace
    env: dict[str, str] = field(default_factory=dict)  # overrides node_env()
    namespace: str = ""  # e.g. "/robot1": every node, and every relative name it uses, under it

    def start(self, executable: str, params: dict | None = None, use_config: bool = True,
              remaps: dict[str, str] | None = None) -> NodeProcess:
        cmd = [*self.prefix, sys.executable, "-m", "snare_ros.executables", executable, "--ros-args"]
        config = config_dir() / PARAMETER_FILES.get(executable, f"{executable}.yaml")
        if use_config and config.exists():
            cmd += ["--params-file", str(config)]
        if self.namespace:
            cmd += ["-r", f"__ns:={self.namespace}"]
        for key, value in (params or {}).items():
            cmd += ["-p", f"{key}:={_param_text(value)}"]
        for source, target in (remaps or {}).items():
            cmd += ["-r", f"{source}:={target}"]
        out = None
        log = None
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            log = self.log_dir / f"{executable}.log"
            out = log.open("w")
        proc = subprocess.Popen(cmd, env={**node_env(), **self.env}, stdout=out,
                                stderr=subprocess.STDOUT if out else None)
        node = NodeProcess(executable, proc, log)
        self.processes.append(node)
        return node

    def poll_failed(self) -> NodeProcess | None:
        return next((n for n in self.processes if n.process.poll() is not None), None)

    def stop(self, grace: float = 10.0) -> dict[str, int]:
        for n in self.processes:
            if n.process.poll() is None:
                n.process.send_signal(signal.SIGINT)
        deadline = time.monotonic() + grace
        for n in self.processes:
            try:
                n.process.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                n.process.kill()
                n.process.wait()
        return {n.name: n.process.returncode for n in self.processes}

    def __enter__(self) -> ProcessGroup:
        return self

    def __exit__(self, *_exc) -> None:
        self.stop()


def _param_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_param_text(v) for v in value) + "]"
    if isinstance(value, str):
        return value if value else "''"
    return repr(value)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """The launcher's options. Node names are checked here, not with argparse's choices: before Python 3.12
    argparse checks a nargs="*" positional's default list against its choices and rejects it."""
    parser = argparse.ArgumentParser(description="Start snare_ros's node processes (ros2 launch's stand-in).")
    parser.add_argument("nodes", nargs="*", metavar="node",
                        help=f"executables to start, of {', '.join(sorted(NODES))} (default: {' '.join(PIPELINE)})")
    parser.add_argument("--log-dir", type=Path, help="write each node's output to <log-dir>/<node>.log")
    parser.add_argument("--remap", action="append", default=[], metavar="FROM:=TO",
                        help="remap a topic in every node started (ROS's -r), e.g. to keep a topic off a network")
    parser.add_argument("--namespace", default="", metavar="NS",
                        help="start every node in namespace NS (ROS's -r __ns:=NS), e.g. /robot1 for a second "
                             "pipeline on the same domain")
    args = parser.parse_args(argv)
    if args.namespace and not args.namespace.startswith("/"):
        parser.error(f"--namespace takes an absolute namespace such as /robot1, got {args.namespace}")
    if any(":=" not in r for r in args.remap):
        parser.error(f"--remap takes FROM:=TO, got {', '.join(r for r in args.remap if ':=' not in r)}")
    args.remap = dict(r.split(":=", 1) for r in args.remap)
    unknown = [name for name in args.nodes if name not in NODES]
    if unknown:
        parser.error(f"unknown node {', '.join(unknown)} (choose from {', '.join(sorted(NODES))})")
    args.nodes = args.nodes or list(PIPELINE)
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    stop = {"now": False}
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.update(now=True))
    with ProcessGroup(args.log_dir, namespace=args.namespace) as group:
        for name in args.nodes:
            group.start(name, remaps=args.remap)
        while not stop["now"]:
            failed = group.poll_failed()
            if failed is not None:
                print(f"{failed.name} exited with code {failed.process.returncode}; stopping", file=sys.stderr)
                return 1
            time.sleep(0.2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
