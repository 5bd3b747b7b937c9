"""Each pytest run talks on its own ROS domain so that concurrent runs never cross."""

import os
import random

import pytest
import rclpy

os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(1, 100)))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("HF_HUB_OFFLINE", "1")


@pytest.fixture(scope="module")
def ros():
    """rclpy in the test process, for modules whose tests talk to node processes."""
    rclpy.init()
    yield
    rclpy.shutdown()
