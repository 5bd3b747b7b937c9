"""SimWorld: the table, the Panda, its wrist camera and the objects, stepping on the simulator's clock."""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from .camera import CameraSpec, Frame, render
from .geometry import Pose, look_at, spherical_eye
from .panda import HAND_LINK, IkTolerance, Panda, UnreachableError
from .scene import Scene, SceneObject, spawn_primitive

PHYSICS_HZ = 240
TABLE_SIZE = (0.8, 1.2, 0.05)
TABLE_CENTRE = (0.55, 0.0)  # the Panda stands on its own pedestal behind the table edge
TABLE_RGBA = (0.62, 0.52, 0.42, 1.0)  # SimSNARE's renders stand on the same colour
GRASP_OFFSET = 0.105  # panda_hand to the fingertips' grasp point, along the hand's z axis


@dataclass(frozen=True)
class Vantage:
    """A camera viewpoint looking at the workspace centre from azimuth/elevation (degrees) and distance."""

    azimuth_deg: float
    elevation_deg: float
    distance: float


DEFAULT_VANTAGES = {
    "initial": Vantage(180.0, 55.0, 0.45),
    "left": Vantage(120.0, 50.0, 0.45),
    "right": Vantage(-120.0, 50.0, 0.45),
    "left_high": Vantage(100.0, 70.0, 0.45),
    "right_high": Vantage(-100.0, 70.0, 0.45),
    "top": Vantage(180.0, 85.0, 0.5),
    "far_left": Vantage(45.0, 60.0, 0.45),
    "far_right": Vantage(-45.0, 60.0, 0.45),
}


@dataclass(frozen=True)
class WorldConfig:
    camera: CameraSpec = field(default_factory=CameraSpec)
    # The camera's optical frame in panda_hand's frame: on the hand's side, looking along the fingers.
    camera_mount: Pose = field(default_factory=lambda: Pose.of((0.065, 0.0, 0.03), (0.0, 0.0, -0.7071068, 0.7071068)))
    workspace_centre: tuple[float, float, float] = (0.5, 0.0, 0.05)
    vantages: dict[str, Vantage] = field(default_factory=lambda: dict(DEFAULT_VANTAGES))
    tolerance: IkTolerance = field(default_factory=IkTolerance)
    table_clearance_m: float = 0.02


@dataclass(frozen=True)
class MoveResult:
    reached: Pose
    position_error: float
    orientation_error: float
    sim_seconds: float


class SimWorld:
    """One pybullet DIRECT world. Methods are thread-safe: the ROS nodes call them from executor threads."""

    def __init__(self, config: WorldConfig | None = None) -> None:
        self.config = config or WorldConfig()
        self.lock = threading.RLock()
        self.client = p.connect(p.DIRECT)
        p.setGravity(0, 0, -9.81, physicsClientId=self.client)
        p.setTimeStep(1.0 / PHYSICS_HZ, physicsClientId=self.client)
        self.table = self._make_table()
        self.panda = Panda(self.client)
        self.sim_time = 0.0
        self.objects: dict[str, int] = {}
        self.scene = Scene()
        self._trajectory: list[np.ndarray] = []

    def close(self) -> None:
        with self.lock:
            if p.isConnected(self.client):
                p.disconnect(self.client)

    def _make_table(self) -> int:
        half = [s / 2 for s in TABLE_SIZE]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=self.client)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=TABLE_RGBA,
                                  physicsClientId=self.client)
        return p.createMultiBody(0, col, vis, [*TABLE_CENTRE, -half[2]], physicsClientId=self.client)

    # Scenes
    def load_scene(self, scene: Scene, settle_seconds: float = 0.5) -> dict[str, int]:
        """Replace the objects with scene's; returns object name -> pybullet body id."""
        with self.lock:
            self.clear_scene()
            for obj in scene.objects:
                body = (self._spawn_dataset_object(scene.dataset_dir, obj) if obj.dataset_id
                        else spawn_primitive(self.client, obj))
                self.objects[obj.name] = body
            self.scene = scene
            self.step(int(settle_seconds * PHYSICS_HZ))
            return dict(self.objects)

    def _spawn_dataset_object(self, dataset_dir: str | None, obj: SceneObject) -> int:
        """A SimSNARE object, rebuilt from the dataset's objects.json."""
        from snare_ros.dataset.simsnare import load_object

        from .objects import spawn_object

        if dataset_dir is None:
            raise ValueError(f"object {obj.name!r} names dataset_id {obj.dataset_id!r}, the scene no dataset_dir")
        return spawn_object(self.client, load_object(dataset_dir, obj.dataset_id), (obj.x, obj.y), obj.yaw)

    def clear_scene(self) -> None:
        with self.lock:
            for body in self.objects.values():
                p.removeBody(body, physicsClientId=self.client)
            self.objects.clear()
            self.scene = Scene()

    def reset(self) -> None:
        """Reload the current scene and put the arm at the initial vantage point."""
        with self.lock:
            self.load_scene(self.scene)
            self.panda.set_joints(self.panda.solve_ik(self.hand_goal(self.vantage_pose("initial")),
                                                      self.config.tolerance))

    def ground_truth(self) -> list[dict]:
        """Name, body id, position and orientation (xyzw) of every object, for tests and benchmarks."""
        with self.lock:
            out = []
            for name, body in self.objects.items():
                pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=self.client)
                out.append({"name": name, "body": body, "position": list(pos), "orientation": list(orn)})
            return out

    # Clock
    def step(self, steps: int = 1) -> None:
        """Advance physics; a motion in progress advances one waypoint per step."""
        with self.lock:
            for _ in range(steps):
                if self._trajectory:
                    self.panda.command(self._trajectory.pop(0))
                p.stepSimulation(physicsClientId=self.client)
                self.sim_time += 1.0 / PHYSICS_HZ

    @property
    def moving(self) -> bool:
        return bool(self._trajectory)

    def joints(self) -> np.ndarray:
        with self.lock:
            return self.panda.joints()

    def hand_pose(self) -> Pose:
        with self.lock:
            return self.panda.link_pose(HAND_LINK)

    # Camera
    def camera_pose(self) -> Pose:
        with self.lock:
            return self.panda.link_pose(HAND_LINK) * self.config.camera_mount

    def capture(self, spec: CameraSpec | None = None) -> Frame:
        with self.lock:
            return render(self.client, spec or self.config.camera, self.camera_pose())

    # Motion
    def vantage_pose(self, name: str) -> Pose:
        if name not in self.config.vantages:
            raise KeyError(f"unknown vantage point {name!r}; known: {', '.join(sorted(self.config.vantages))}")
        v = self.config.vantages[name]
        centre = self.config.workspace_centre
        return look_at(spherical_eye(centre, v.azimuth_deg, v.elevation_deg, v.distance), centre)

    def hand_goal(self, camera_goal: Pose) -> Pose:
        return camera_goal * self.config.camera_mount.inverse()

    def pregrasp_pose(self, target, height: float) -> Pose:
        """Hand pose above target with the fingers pointing straight down."""
        return Pose.of(np.asarray(target, float) + (0.0, 0.0, height + GRASP_OFFSET), (1.0, 0.0, 0.0, 0.0))

    def plan_camera_move(self, camera_goal: Pose) -> list[np.ndarray]:
        """Checked waypoints that bring the camera to camera_goal; raises UnreachableError with the reason."""
        if camera_goal.position[2] < self.config.table_clearance_m:
            raise UnreachableError(f"the camera goal is {camera_goal.position[2] * 100:.1f} cm above the table, "
                                   f"below the {self.config.table_clearance_m * 100:.0f} cm clearance")
        return self.plan_hand_move(self.hand_goal(camera_goal))

    def plan_hand_move(self, hand_goal: Pose) -> list[np.ndarray]:
        """Checked waypoints that bring panda_hand to hand_goal without touching the table or the objects."""
        with self.lock:
            q = self.panda.solve_ik(hand_goal, self.config.tolerance)
            return self.panda.plan(q, [self.table, *self.objects.values()], self.config.table_clearance_m)

    def stop_motion(self) -> None:
        with self.lock:
            self._trajectory = [self.panda.joints()]

    def start_motion(self, waypoints: list[np.ndarray]) -> None:
        with self.lock:
            self._trajectory = list(waypoints) + [waypoints[-1]] * (PHYSICS_HZ // 2)

    def move_camera(self, camera_goal: Pose) -> MoveResult:
        """Plan and execute a move synchronously (library use; the arm node steps on the clock instead)."""
        return self.settle_result(camera_goal, self.run_motion(self.plan_camera_move(camera_goal)))

    def run_motion(self, waypoints: list[np.ndarray]) -> float:
        """Execute planned waypoints synchronously; the simulated seconds they took."""
        start = self.sim_time
        self.start_motion(waypoints)
        while self.moving:
            self.step(PHYSICS_HZ // 10)
        return self.sim_time - start

    def settle_result(self, camera_goal: Pose, sim_seconds: float) -> MoveResult:
        reached = self.camera_pose()
        pos_err, orn_err = reached.distance_to(camera_goal)
        return MoveResult(reached, pos_err, orn_err, sim_seconds)


__all__ = ["SimWorld", "WorldConfig", "Vantage", "MoveResult", "UnreachableError", "SceneObject", "Scene"]
