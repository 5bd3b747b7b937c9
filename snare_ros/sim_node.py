"""The `sim` executable: one pybullet world shared by the camera and arm nodes, on one executor.

pybullet DIRECT lives inside one process, so the world, the camera driver and the arm driver run
together here. SimNode owns the simulator itself: its physics clock, the scene on the table and the
ground truth; CameraNode and ArmNode are the parts a real robot replaces with its drivers.
"""

from __future__ import annotations

import json
import threading
import time

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from std_msgs.msg import String
from std_srvs.srv import Trigger

from snare_ros import qos
from snare_ros.launcher import config_dir
from snare_ros.node_runner import ParameterError, declare, run
from snare_ros.sim.panda import UnreachableError
from snare_ros.sim.scene import Scene, read_scene_file
from snare_ros.sim.world import PHYSICS_HZ, SimWorld

CLOCK_HZ = 50.0
# A render holds the GIL for a frame's time; the clock catches up after such stalls, not after longer ones.
MAX_LAG_S = 0.5


SIM_TIME_REASON = "use_sim_time needs a /clock and nothing publishes one here: every stamp would stay at zero"


class SimNode(Node):
    """Steps physics on the simulator's own clock and loads scenes given by the scene_file parameter."""

    def __init__(self, world: SimWorld) -> None:
        super().__init__("sim")
        if self.get_parameter("use_sim_time").value:
            raise ParameterError(f"parameter 'use_sim_time': {SIM_TIME_REASON}")
        self.world = world
        self.real_time_factor = declare(self, "real_time_factor", 1.0,
                                        "Simulated seconds per wall second", 0.01, 100.0)
        scene_file = declare(self, "scene_file", "", "JSON scene to load (empty: a clear table)")
        self.scene_dirs = declare(self, "scene_dirs", [str(config_dir() / "scenes")],
                                  "Directories scene files may be read from; any other scene_file is refused",
                                  read_only=True)
        self.truth_pub = self.create_publisher(String, "/sim/ground_truth", qos.LATCHED)
        self.create_service(Trigger, "/sim/reset", self.handle_reset)
        try:
            self.load(scene_file)
        except ValueError as err:
            raise ParameterError(f"parameter 'scene_file': {err}") from err
        self.add_on_set_parameters_callback(self.on_parameters)
        self.last_tick = time.monotonic()
        # Physics steps on a thread of its own: a render holds the GIL for a frame's time, and a timer's
        # dispatch through the executor needs the GIL several times per call, so the clock fell behind.
        self.stopping = threading.Event()
        self.clock = threading.Thread(target=self.run_clock, name="sim-clock", daemon=True)
        self.clock.start()

    def run_clock(self) -> None:
        while not self.stopping.wait(1.0 / CLOCK_HZ):
            self.tick()

    def close(self) -> None:
        self.stopping.set()
        self.clock.join(timeout=5.0)

    def tick(self) -> None:
        """Step physics to where real_time_factor puts the simulated clock now."""
        rate = PHYSICS_HZ * self.real_time_factor
        now = time.monotonic()
        self.last_tick = max(self.last_tick, now - MAX_LAG_S)
        steps = int((now - self.last_tick) * rate)
        if steps > 0:
            self.world.step(steps)
            self.last_tick += steps / rate

    def load(self, scene_file: str) -> None:
        """Load a scene, or raise ValueError with the reason and leave the table as it was."""
        scene = read_scene_file(scene_file, self.scene_dirs) if scene_file else Scene()
        loaded = self.world.load_scene(scene)
        for warning in loaded.warnings:
            self.get_logger().warning(f"scene {scene_file}: {warning}")
        self.publish_truth()
        self.get_logger().info(f"scene {scene_file or '(clear table)'}: {', '.join(loaded.bodies) or 'no objects'}")

    def publish_truth(self) -> None:
        truth = {"sim_time": self.world.sim_time, "table": self.world.table, "robot": self.world.panda.body,
                 "objects": self.world.ground_truth()}
        self.truth_pub.publish(String(data=json.dumps(truth)))

    def on_parameters(self, params) -> SetParametersResult:
        for param in params:
            if param.name == "scene_file":
                try:
                    self.load(param.value)
                except ValueError as err:
                    self.get_logger().error(str(err))
                    return SetParametersResult(successful=False, reason=str(err))
            elif param.name == "real_time_factor":
                self.real_time_factor = param.value
        return SetParametersResult(successful=True)

    def handle_reset(self, _request, response: Trigger.Response) -> Trigger.Response:
        try:
            self.world.reset()
        except (ValueError, UnreachableError) as err:  # the scene's dataset went away, the vantage was changed
            response.success, response.message = False, f"reset failed: {err}"
            self.get_logger().error(response.message)
        else:
            response.success, response.message = True, "scene reloaded, camera at the initial vantage point"
        self.publish_truth()
        return response


def run_with_world(drivers: list[type[Node]], argv: list[str] | None = None) -> int:
    """Run SimNode and the given driver node classes (camera, arm) around one new SimWorld."""

    def nodes():
        world = SimWorld()
        built = [SimNode(world), *(driver(world) for driver in drivers)]
        for node in built:
            node.add_on_set_parameters_callback(refuse_sim_time)
        return built

    return run(nodes, argv)


def refuse_sim_time(params) -> SetParametersResult:
    """The simulator stamps with the wall clock; a node switched to sim time would stamp zero."""
    if any(param.name == "use_sim_time" and param.value for param in params):
        return SetParametersResult(successful=False, reason=SIM_TIME_REASON)
    return SetParametersResult(successful=True)


def main(argv: list[str] | None = None) -> int:
    from snare_ros.arm_node import ArmNode
    from snare_ros.camera_node import CameraNode

    return run_with_world([ArmNode, CameraNode], argv)


if __name__ == "__main__":
    import sys

    sys.exit(main())
