"""The timing breakdown: splitting a look, adding stages, the selector's model share, the sim's clock."""

import time

import pytest
from rclpy.parameter import Parameter

from snare_ros.constants import PHYSICS_HZ
from snare_ros.sim.world import SimWorld
from snare_ros.sim_node import MAX_LAG_S, SimNode
from snare_ros.timing import STAGES, LookTimes, Timings


def test_a_look_splits_into_wait_render_transport_and_segmentation():
    timings = Timings(frame_wait=1.0)
    LookTimes(called=10.0, captured=10.15, published=10.27, received_all=10.28, segmented=10.40,
              delivered=10.41).add_to(timings)
    assert timings.frame_wait == pytest.approx(1.15)
    assert timings.rendering == pytest.approx(0.12)
    assert timings.transport == pytest.approx(0.02)
    assert timings.segmentation == pytest.approx(0.12)


def test_only_what_follows_the_call_counts_for_a_frame_captured_before_it():
    timings = Timings()
    LookTimes(called=10.0, captured=9.9, published=10.1, received_all=10.1, segmented=10.2,
              delivered=10.2).add_to(timings)
    assert timings.frame_wait == 0.0 and timings.rendering == pytest.approx(0.1)
    assert timings.segmentation == pytest.approx(0.1) and timings.transport == pytest.approx(0.0)
    late = Timings()
    LookTimes(10.0, 9.0, 9.1, 9.1, 9.5, 10.05).add_to(late)  # already segmented: only its delivery counts
    assert (late.rendering, late.segmentation, late.transport) == (0.0, 0.0, pytest.approx(0.05))


def test_timings_add_stage_by_stage_and_compute_leaves_out_motion_and_waits():
    total = Timings(motion=2.0, rendering=0.1, head=0.01).plus(Timings(motion_sim_s=1.5, rendering=0.2, encoding=0.3))
    assert (total.motion, total.motion_sim_s, total.rendering) == (2.0, 1.5, pytest.approx(0.3))
    assert total.compute == pytest.approx(0.61)
    assert set(STAGES) < set(Timings.__dataclass_fields__)


@pytest.fixture
def sim_node(ros):
    world = SimWorld()
    node = SimNode(world)
    node.close()  # its clock thread stops: the tests tick by hand
    yield node
    node.destroy_node()
    world.close()


def test_the_sim_clock_catches_up_after_a_stall_at_its_real_time_factor(sim_node):
    """A render holds the GIL for a frame's time; the simulated time it cost is stepped afterwards."""
    assert sim_node.set_parameters([Parameter("real_time_factor", value=4.0)])[0].successful
    start = sim_node.world.sim_time
    sim_node.last_tick = time.monotonic() - 0.2
    sim_node.tick()
    assert sim_node.world.sim_time - start == pytest.approx(0.8, abs=2 / PHYSICS_HZ)


def test_the_sim_clock_does_not_catch_up_longer_stalls(sim_node):
    start = sim_node.world.sim_time
    sim_node.last_tick = time.monotonic() - 5.0
    sim_node.tick()
    rate = sim_node.settings.value.real_time_factor
    assert sim_node.world.sim_time - start == pytest.approx(MAX_LAG_S * rate, abs=0.05)


def test_a_result_message_gives_its_breakdown_and_a_line_for_people():
    from snare_msgs.msg import GroundingResult

    from snare_ros.ros_io import timings_of

    result = GroundingResult(motion_time=3.0, arm_wait_time=0.5, motion_sim_time=2.4, frame_wait_time=0.1,
                             render_time=0.12, transport_time=0.02, segmentation_time=0.2, encoding_time=0.05,
                             head_time=0.004, publication_time=0.001)
    timings = timings_of(result)
    assert timings.motion == pytest.approx(2.5) and timings.arm_wait == pytest.approx(0.5)
    assert timings.compute == pytest.approx(0.374, abs=1e-6)
    line = timings.describe()
    assert "motion 2.5 s (2.4 sim s)" in line and "waiting for the arm 0.50" in line and "head 0.004" in line
