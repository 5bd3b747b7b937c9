"""Arm node: moves the wrist camera to vantage points (an action) and the gripper above a chosen object."""

from __future__ import annotations

import dataclasses
import threading
import time
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import JointState
from snare_msgs.action import MoveToVantage
from snare_msgs.msg import GroundingResult, VantagePoint, VantageTable
from std_msgs.msg import Header

from snare_ros import qos
from snare_ros.node_runner import ParameterError
from snare_ros.parameters import described
from snare_ros.ros_io import msg_to_pose, pose_to_msg, to_stamp
from snare_ros.ros_parameters import ConfigParameters
from snare_ros.sim.panda import ARM_JOINTS, UnreachableError
from snare_ros.sim.world import DEFAULT_VANTAGES, SimWorld, Vantage

FEEDBACK_PERIOD = 0.05
CHOSEN = (GroundingResult.STATUS_OK, GroundingResult.STATUS_UNSURE, GroundingResult.STATUS_VANTAGE_UNREACHABLE)


@dataclass(frozen=True)
class ArmConfig:
    initial_vantage: str = described("initial", "Vantage point the arm starts at")
    pregrasp: bool = described(True, "Move the gripper above each chosen object", runtime=True)
    pregrasp_height: float = described(0.12, "Height of the fingertips above a chosen object's centroid, metres",
                                       0.03, 0.5, runtime=True)
    motion_timeout: float = described(20.0, "Longest a motion may take, seconds", 1.0, 300.0, runtime=True)


def _vantage_field(name: str, vantage: Vantage):
    return described((vantage.azimuth_deg, vantage.elevation_deg, vantage.distance),
                     f"Vantage point {name!r}: azimuth and elevation (degrees) and distance (metres) from the "
                     "workspace centre", runtime=True, name=f"vantages.{name}")


def vantage_table(config) -> dict[str, Vantage]:
    """The vantage points of a VantageConfig by name; ValueError naming the parameter of a malformed one."""
    table = {}
    for f in dataclasses.fields(config):
        try:
            table[f.name] = Vantage.parse(getattr(config, f.name))
        except ValueError as err:
            raise ValueError(f"vantages.{f.name}: {err}") from err
    return table


def _check_vantages(config) -> None:
    vantage_table(config)


# One field per vantage point of sim.world's table (its one home), each the parameter vantages.<name>.
VantageConfig = dataclasses.make_dataclass(
    "VantageConfig", [(name, tuple, _vantage_field(name, v)) for name, v in DEFAULT_VANTAGES.items()],
    frozen=True, namespace={"__post_init__": _check_vantages, "__module__": __name__})


class ArmNode(Node):
    """Drives the simulated Panda; a real robot replaces it with a MoveIt-backed server of the same action."""

    NAME = "arm"
    CONFIGS = (ArmConfig, VantageConfig)

    def __init__(self, world: SimWorld) -> None:
        super().__init__(self.NAME)
        self.world = world
        self.settings = ConfigParameters(self, ArmConfig)
        self.vantage_pub = self.create_publisher(VantageTable, "~/vantages", qos.LATCHED)
        self.vantages = ConfigParameters(self, VantageConfig, on_change=self.use_vantages)
        self.use_vantages(self.vantages.value, set())
        initial = self.settings.value.initial_vantage
        try:
            self.world.move_camera(world.vantage_pose(initial))
        except (KeyError, UnreachableError) as err:
            raise ParameterError(f"initial_vantage {initial!r}: {err.args[0]}") from err
        # One motion at a time; a vantage goal preempts a pre-grasp in progress rather than wait for it to end:
        # the answer it shows is already published, and the next request needs the camera on the arm.
        self.motion_lock = threading.Lock()
        self.preempt = threading.Event()
        self.goals = 0  # vantage goals received, so that a pre-grasp planned before one is dropped
        self.action = ActionServer(self, MoveToVantage, "~/move_to_vantage", execute_callback=self.execute,
                                   goal_callback=lambda _goal: GoalResponse.ACCEPT,
                                   cancel_callback=lambda _goal: CancelResponse.ACCEPT,
                                   callback_group=MutuallyExclusiveCallbackGroup())
        self.create_subscription(GroundingResult, "snare/referent", self.on_referent, qos.RESULTS,
                                 callback_group=MutuallyExclusiveCallbackGroup())
        self.joint_pub = self.create_publisher(JointState, "joint_states", qos.SENSOR)
        self.hand_pub = self.create_publisher(PoseStamped, "~/hand_pose", qos.SENSOR)
        self.create_timer(0.1, self.publish_state)
        self.get_logger().info(f"at vantage {initial!r}; vantages: {', '.join(world.config.vantages)}")

    def use_vantages(self, config, _changed: set[str]) -> None:
        """A changed vantage point applies to the next move, and the table goes out on ~/vantages."""
        table = vantage_table(config)
        self.world.config.vantages.update(table)
        header = Header(frame_id="world", stamp=self.get_clock().now().to_msg())
        self.vantage_pub.publish(VantageTable(header=header, vantages=[
            VantagePoint(name=name, azimuth_deg=v.azimuth_deg, elevation_deg=v.elevation_deg, distance=v.distance)
            for name, v in table.items()]))

    def execute(self, goal_handle) -> MoveToVantage.Result:
        received = time.monotonic()
        self.goals += 1
        self.preempt.set()
        with self.motion_lock:
            self.preempt.clear()
            waited = time.monotonic() - received
            result = self.move_to_goal(goal_handle)
        result.wait_seconds = waited
        return result

    def move_to_goal(self, goal_handle) -> MoveToVantage.Result:
        goal = goal_handle.request
        result = MoveToVantage.Result()
        try:
            target = self.world.vantage_pose(goal.vantage) if goal.vantage else msg_to_pose(goal.camera_pose)
            waypoints = self.world.plan_camera_move(target)
        except (KeyError, ValueError, UnreachableError) as err:
            if self.world.moving:  # a pre-grasp this goal preempted: the arm stops where it is
                self.world.stop_motion()
            result.message = f"goal {goal.vantage or 'pose'} rejected: {err.args[0]}"
            result.camera_pose = pose_to_msg(self.world.camera_pose())
            self.get_logger().warning(result.message)
            goal_handle.abort()
            return result
        begun = self.world.sim_time
        outcome = self.follow(waypoints, self.world.camera_pose, target, goal_handle)
        result.motion_seconds = max(0.0, self.world.stopped_sim_time - begun)  # not the wait for this thread
        result.settled = to_stamp(self.world.stopped_at)
        result.camera_pose = pose_to_msg(self.world.camera_pose())
        result.position_error, result.orientation_error = self.world.camera_pose().distance_to(target)
        tol = self.world.config.tolerance
        result.success = (outcome == "done" and result.position_error <= tol.position_m
                          and result.orientation_error <= tol.orientation_deg)
        result.message = (f"reached {goal.vantage or 'pose'}: {result.position_error * 100:.2f} cm, "
                          f"{result.orientation_error:.2f} deg" if result.success
                          else f"{outcome}: {result.position_error * 100:.2f} cm, {result.orientation_error:.2f} deg "
                          "from the goal")
        if outcome == "canceled":
            goal_handle.canceled()
        elif result.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result

    def follow(self, waypoints, current_pose, target, goal_handle=None) -> str:
        """Run a planned motion on the physics clock, with feedback; 'done', 'canceled', 'timed out' or 'preempted'.

        A preempted motion is left running: the vantage goal that preempts it plans from where the arm is
        and replaces it, so the arm never comes to rest in between (a rest would start a render, which holds
        the GIL and the world for a frame's time, that nobody looks at).
        """
        # A vantage goal's end is shown at once, for the look that waits for it; a pre-grasp's at the camera's
        # next period (a frame at its end would be rendered and segmented while the next request's moves run).
        self.world.start_motion(waypoints, show_end=goal_handle is not None)
        start_distance = max(current_pose().distance_to(target)[0], 1e-6)
        deadline = time.monotonic() + self.settings.value.motion_timeout
        while self.world.moving:
            if goal_handle is not None and goal_handle.is_cancel_requested:
                self.world.stop_motion()
                return "canceled"
            if self.preempt.is_set():
                return "preempted"
            if time.monotonic() > deadline:
                self.world.stop_motion()
                return "timed out"
            if goal_handle is None:  # a pre-grasp: woken at once by a vantage goal, at the next period by its end
                self.preempt.wait(FEEDBACK_PERIOD)
                continue
            remaining = current_pose().distance_to(target)[0]
            goal_handle.publish_feedback(MoveToVantage.Feedback(
                progress=float(np.clip(1.0 - remaining / start_distance, 0.0, 1.0)), distance_remaining=remaining))
            self.world.wait_stopped(FEEDBACK_PERIOD)
        return "done"

    def on_referent(self, msg: GroundingResult) -> None:
        """Show the answer: the gripper goes to a pre-grasp pose above the chosen object."""
        if not self.settings.value.pregrasp or msg.status not in CHOSEN or msg.chosen_id == 0:
            return
        p = msg.chosen_position
        goal = self.world.pregrasp_pose((p.x, p.y, p.z), self.settings.value.pregrasp_height)
        goals = self.goals
        try:  # planned outside the motion lock: a vantage goal arriving meanwhile does not wait for it
            waypoints = self.world.plan_hand_move(goal)
        except UnreachableError as err:
            self.get_logger().warning(f"no pre-grasp above object {msg.chosen_id}: {err}")
            return
        with self.motion_lock:
            outcome = ("skipped for a vantage goal" if self.preempt.is_set() or self.goals != goals
                       else self.follow(waypoints, self.world.hand_pose, goal))
        self.get_logger().info(f"pre-grasp above object {msg.chosen_id}: {outcome}")

    def publish_state(self) -> None:
        header = Header(frame_id="world")
        header.stamp = self.get_clock().now().to_msg()
        names = [f"panda_joint{j + 1}" for j in ARM_JOINTS]
        self.joint_pub.publish(JointState(header=header, name=names, position=self.world.joints().tolist()))
        self.hand_pub.publish(PoseStamped(header=header, pose=pose_to_msg(self.world.hand_pose())))

