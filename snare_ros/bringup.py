"""The simulated robot's executables: the sim node and the camera and arm drivers around one SimWorld.

pybullet DIRECT lives inside one process, so the nodes that share a world are brought up together here;
the driver nodes themselves (camera_node, arm_node) know nothing of the executable that hosts them.
`sim` hosts all three. `camera` and `arm` each host their driver with a sim node of its own on a private
world: the sim node's clock steps the physics a driver needs (a camera of a world whose clock never moves
would see an arm that never arrives), and its scene_file loads what the camera is to see.
"""

from __future__ import annotations

from collections.abc import Iterator

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node

from snare_ros.arm_node import ArmNode
from snare_ros.camera_node import CameraNode
from snare_ros.node_runner import ParameterError, run
from snare_ros.sim.world import SimWorld
from snare_ros.sim_node import SimNode

SIM_TIME_REASON = "use_sim_time needs a /clock and nothing publishes one here: every stamp would stay at zero"


# The nodes each executable hosts around one world (config/sim.yaml holds all of their parameters).
HOSTED_NODES: dict[str, tuple[type[Node], ...]] = {
    "sim": (SimNode, ArmNode, CameraNode),
    "camera": (SimNode, CameraNode),
    "arm": (SimNode, ArmNode),
}


def run_with_world(node_types: tuple[type[Node], ...], argv: list[str] | None = None) -> int:
    """Run the given node classes (SimNode and drivers) around one new SimWorld."""

    def nodes() -> Iterator[Node]:
        world = SimWorld()
        for make in node_types:
            node = make(world)
            yield node  # run() destroys it even if a later check or node fails
            if node.get_parameter("use_sim_time").value:
                raise ParameterError(f"parameter 'use_sim_time': {SIM_TIME_REASON}")
            node.add_on_set_parameters_callback(refuse_sim_time)

    return run(nodes, argv)


def refuse_sim_time(params) -> SetParametersResult:
    """The simulator stamps with the wall clock; a node switched to sim time would stamp zero."""
    if any(param.name == "use_sim_time" and param.value for param in params):
        return SetParametersResult(successful=False, reason=SIM_TIME_REASON)
    return SetParametersResult(successful=True)


def sim_main(argv: list[str] | None = None) -> int:
    """The `sim` executable: sim, camera and arm nodes on one world."""
    return run_with_world(HOSTED_NODES["sim"], argv)


def camera_main(argv: list[str] | None = None) -> int:
    """The `camera` executable: the camera and a sim node on a private world."""
    return run_with_world(HOSTED_NODES["camera"], argv)


def arm_main(argv: list[str] | None = None) -> int:
    """The `arm` executable: the arm and a sim node on a private world."""
    return run_with_world(HOSTED_NODES["arm"], argv)
