"""Each pytest run talks on its own ROS domain so that concurrent runs never cross."""

from __future__ import annotations

import os
import random
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import pytest
import rclpy

if TYPE_CHECKING:  # imported when a pipeline starts, not by every test module
    from snare_ros.launcher import ProcessGroup
    from snare_ros.probe import PipelineClient

os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(1, 100)))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("HF_HUB_OFFLINE", "1")


@pytest.fixture(scope="module")
def ros():
    """rclpy in the test process, for modules whose tests talk to node processes."""
    rclpy.init()
    yield
    rclpy.shutdown()


@dataclass
class Pipeline:
    group: ProcessGroup
    client: PipelineClient


@contextmanager
def pipeline_processes(log_dir: Path, client_name: str, sim: dict | None = None,
                       grounder: dict | None = None, namespace: str = "") -> Iterator[Pipeline]:
    """The sim (two blocks, 4x real time), segmenter and grounder processes, and a client that has seen them,
    all under namespace (e.g. /robot1; the root one by default)."""
    from snare_ros.launcher import ProcessGroup, config_dir
    from snare_ros.probe import PipelineClient

    two_blocks = str(config_dir() / "scenes" / "two_blocks.json")
    with ProcessGroup(log_dir, namespace=namespace) as group:
        group.start("sim", {"scene_file": two_blocks, "real_time_factor": 4.0, "rate_hz": 5.0, **(sim or {})})
        group.start("segmenter")
        group.start("grounder", grounder)
        client = PipelineClient(client_name, namespace)
        try:
            client.wait_ready()
            yield Pipeline(group, client)
        finally:
            client.close()


@pytest.fixture(scope="session")
def start_pipeline():
    """pipeline_processes, for a module's fixture: `with start_pipeline(log_dir, name, grounder={...}) as p:`."""
    return pipeline_processes
