"""Sim node: the simulator itself, its physics clock, the scene on the table and the ground truth.

pybullet DIRECT lives inside one process, so this node shares its SimWorld with the camera and arm driver
nodes there (snare_ros.bringup); they are the parts a real robot replaces with its drivers.
"""

from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from std_msgs.msg import String
from std_srvs.srv import Trigger

from snare_ros import qos
from snare_ros.constants import PHYSICS_HZ
from snare_ros.launcher import config_dir
from snare_ros.node_runner import ParameterError
from snare_ros.parameters import described
from snare_ros.ros_parameters import ConfigParameters
from snare_ros.sim.panda import UnreachableError
from snare_ros.sim.scene import Scene, read_scene_file
from snare_ros.sim.world import SimWorld, check_scene

# A motion ends at a tick: at 200 Hz its end is seen within 5 ms (physics steps at PHYSICS_HZ regardless).
CLOCK_HZ = 200.0
# A render holds the GIL for a frame's time; the clock catches up after such stalls, not after longer ones.
MAX_LAG_S = 0.5


@dataclass(frozen=True)
class SimConfig:
    real_time_factor: float = described(1.0, "Simulated seconds per wall second", 0.01, 100.0, runtime=True)
    scene_file: str = described("", "JSON scene to load (empty: a clear table)", runtime=True)
    scene_dirs: tuple[str, ...] = described((str(config_dir() / "scenes"),),
                                            "Directories scene files may be read from; any other scene_file is "
                                            "refused", shown="the package's config/scenes")


class SimNode(Node):
    """Steps physics on the simulator's own clock and loads scenes given by the scene_file parameter."""

    NAME = "sim"
    CONFIGS = (SimConfig,)

    def __init__(self, world: SimWorld) -> None:
        super().__init__(self.NAME)
        self.world = world
        self.truth_pub = self.create_publisher(String, "sim/ground_truth", qos.LATCHED)
        self.create_service(Trigger, "~/reset", self.handle_reset)
        self.settings = ConfigParameters(self, SimConfig, on_change=self.on_change)
        try:
            self.load(self.settings.value.scene_file)
        except ValueError as err:
            raise ParameterError(f"parameter 'scene_file': {err}") from err
        self.add_on_set_parameters_callback(self.check_scene_file)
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
        rate = PHYSICS_HZ * self.settings.value.real_time_factor
        now = time.monotonic()
        self.last_tick = max(self.last_tick, now - MAX_LAG_S)
        steps = int((now - self.last_tick) * rate)
        if steps > 0:
            self.world.step(steps)
            self.last_tick += steps / rate

    def read_scene(self, scene_file: str) -> Scene:
        return read_scene_file(scene_file, self.settings.value.scene_dirs) if scene_file else Scene()

    def load(self, scene_file: str) -> None:
        """Load a scene, or raise ValueError with the reason and leave the table as it was."""
        loaded = self.world.load_scene(self.read_scene(scene_file))
        for warning in loaded.warnings:
            self.get_logger().warning(f"scene {scene_file}: {warning}")
        self.publish_truth()
        self.get_logger().info(f"scene {scene_file or '(clear table)'}: {', '.join(loaded.bodies) or 'no objects'}")

    def check_scene_file(self, params) -> SetParametersResult:
        """A new scene_file is refused with the reason unless its scene would load (the load follows the set)."""
        for param in params:
            if param.name == "scene_file":
                try:
                    check_scene(self.read_scene(param.value))
                except ValueError as err:
                    self.get_logger().error(str(err))
                    return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def on_change(self, config: SimConfig, changed: set[str]) -> None:
        if "scene_file" in changed:
            try:
                self.load(config.scene_file)
            except ValueError as err:  # the file or its dataset changed since it was checked
                self.get_logger().error(f"scene {config.scene_file} not loaded: {err}")

    def publish_truth(self) -> None:
        truth = {"sim_time": self.world.sim_time, "table": self.world.table, "robot": self.world.panda.body,
                 "objects": self.world.ground_truth()}
        self.truth_pub.publish(String(data=json.dumps(truth)))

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
