"""SimWorld: the table, the Panda, its wrist camera and the objects, stepping on the simulator's clock."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from itertools import combinations
from pathlib import Path

import numpy as np
import pybullet as p

from snare_ros.constants import PHYSICS_HZ

from .camera import CameraSpec, Frame, render
from .geometry import Pose, look_at, spherical_eye
from .panda import HAND_LINK, IkTolerance, Panda, UnreachableError
from .scene import Scene, SceneError, SceneObject, spawn_primitive

TABLE_SIZE = (0.8, 1.2, 0.05)
TABLE_CENTRE = (0.55, 0.0)  # the Panda stands on its own pedestal behind the table edge
TABLE_RGBA = (0.62, 0.52, 0.42, 1.0)  # SimSNARE's renders stand on the same colour
GRASP_OFFSET = 0.105  # panda_hand to the fingertips' grasp point, along the hand's z axis
# Objects interpenetrating deeper than this are refused: the solver would push them apart at the first step.
OVERLAP_TOLERANCE_M = 0.002
# Objects closer than this are loaded with a warning: they may look like one object to the segmenter.
NEAR_GAP_M = 0.01
MAX_VANTAGE_DISTANCE_M = 2.0


@dataclass(frozen=True)
class Vantage:
    """A camera viewpoint looking at the workspace centre from azimuth/elevation (degrees) and distance."""

    azimuth_deg: float
    elevation_deg: float
    distance: float

    @staticmethod
    def parse(values) -> Vantage:
        """A vantage from [azimuth, elevation, distance]; ValueError saying what is wrong."""
        if len(values) != 3 or not all(isinstance(v, float) and math.isfinite(v) for v in values):
            raise ValueError(f"needs [azimuth_deg, elevation_deg, distance_m], three finite numbers, "
                             f"got {list(values)}")
        azimuth, elevation, distance = values
        if not -90.0 <= elevation <= 90.0:
            raise ValueError(f"elevation {elevation} is outside [-90, 90] degrees")
        if not 0.0 < distance <= MAX_VANTAGE_DISTANCE_M:
            raise ValueError(f"distance {distance} is outside (0, {MAX_VANTAGE_DISTANCE_M}] metres")
        return Vantage(azimuth, elevation, distance)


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


@dataclass(frozen=True)
class LoadedScene:
    bodies: dict[str, int]  # object name -> pybullet body id
    warnings: list[str]  # placements that load but may not be what was meant


Spawner = Callable[[int], int]  # spawns one object into a pybullet client, returns its body id


class SimWorld:
    """One pybullet DIRECT world. Methods are thread-safe: the ROS nodes call them from executor threads."""

    def __init__(self, config: WorldConfig | None = None) -> None:
        self.config = config or WorldConfig()
        self.lock = threading.RLock()
        self.client = p.connect(p.DIRECT)
        p.setGravity(0, 0, -9.81, physicsClientId=self.client)
        p.setTimeStep(1.0 / PHYSICS_HZ, physicsClientId=self.client)
        self.table = make_table(self.client)
        self.panda = Panda(self.client)
        self.sim_time = 0.0
        self.objects: dict[str, int] = {}
        self.scene = Scene()
        self.scene_version = 0  # counts scene changes: a renderer elsewhere rebuilds the objects when it moves
        self._trajectory: list[np.ndarray] = []
        self._stopped = threading.Event()
        self._stopped.set()
        self.stop_listeners: list[Callable[[], None]] = []  # called on the clock's thread as a shown motion ends
        self.scene_listeners: list[Callable[[], None]] = []  # called by load_scene before it returns
        self.stopped_at = 0.0  # system-clock time the last motion ended: frames after it show where it went
        self._show_end = True  # whether the motion in progress is shown as it ends (start_motion's show_end)
        self.shown_stop_at = 0.0  # system-clock time the last shown motion ended
        self.stopped_sim_time = 0.0

    def close(self) -> None:
        with self.lock:
            if p.isConnected(self.client):
                p.disconnect(self.client)

    # Scenes
    def load_scene(self, scene: Scene, settle_seconds: float = 0.5) -> LoadedScene:
        """Replace the objects with scene's; a SceneError, raised before anything changes, refuses it.

        The arm goes back to the initial vantage point first: after a pre-grasp its fingers hang over the
        table, where a new object could spawn inside them and make every later move unreachable. The scene
        listeners run after the world's lock is released (a renderer elsewhere builds the scene then).
        """
        spawners, warnings = check_scene(scene)
        with self.lock:
            self.clear_scene()
            self.go_home()
            for obj, spawn in zip(scene.objects, spawners, strict=True):
                self.objects[obj.name] = spawn(self.client)
            self.scene = scene
            self.scene_version += 1
            self.step(int(settle_seconds * PHYSICS_HZ))
            loaded = LoadedScene(dict(self.objects), warnings)
        for listener in self.scene_listeners:
            listener()
        return loaded

    def clear_scene(self) -> None:
        with self.lock:
            for body in self.objects.values():
                p.removeBody(body, physicsClientId=self.client)
            self.objects.clear()
            self.scene = Scene()
            self.scene_version += 1

    def reset(self) -> None:
        """Reload the current scene, which puts the arm at the initial vantage point."""
        self.load_scene(self.scene)

    def go_home(self) -> None:
        """Stop any motion and put the arm at the initial vantage point at once."""
        with self.lock:
            home = self.panda.solve_ik(self.hand_goal(self.vantage_pose("initial")), self.config.tolerance)
            self.panda.set_joints(home)
            self._trajectory = [home]  # the next step ends the motion there, as a move's last waypoint does
            self._show_end = False  # a look comes after a move, which shows its own end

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
                    if not self._trajectory:
                        self.stopped_at, self.stopped_sim_time = time.time(), self.sim_time + 1.0 / PHYSICS_HZ
                        self._stopped.set()
                        if self._show_end:
                            self.shown_stop_at = self.stopped_at
                            for listener in self.stop_listeners:
                                listener()
                p.stepSimulation(physicsClientId=self.client)
                self.sim_time += 1.0 / PHYSICS_HZ

    @property
    def moving(self) -> bool:
        return bool(self._trajectory)

    def wait_stopped(self, timeout: float) -> bool:
        """Block until a motion in progress ends (True) or timeout seconds pass (False): whoever waits for
        the arm learns of its stop at once, not at its next poll."""
        return self._stopped.wait(timeout)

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
        if not (np.isfinite(hand_goal.position).all() and np.isfinite(hand_goal.orientation).all()):
            raise UnreachableError(f"the goal {hand_goal.position.tolist()} is not a finite pose")
        with self.lock:
            q = self.panda.solve_ik(hand_goal, self.config.tolerance)
            return self.panda.plan(q, [self.table, *self.objects.values()], self.config.table_clearance_m)

    def stop_motion(self) -> None:
        with self.lock:
            self._trajectory = [self.panda.joints()]

    def start_motion(self, waypoints: list[np.ndarray], show_end: bool = True) -> None:
        """Follow waypoints on the physics clock; show_end: the camera shows where the motion ends at once (a
        look waits for that frame), rather than at its next period."""
        with self.lock:
            self._trajectory = list(waypoints) + [waypoints[-1]] * (PHYSICS_HZ // 2)
            self._show_end = show_end
            self._stopped.clear()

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


def make_table(client: int) -> int:
    half = [s / 2 for s in TABLE_SIZE]
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=TABLE_RGBA, physicsClientId=client)
    return p.createMultiBody(0, col, vis, [*TABLE_CENTRE, -half[2]], physicsClientId=client)


def check_scene(scene: Scene) -> tuple[list[Spawner], list[str]]:
    """Everything that can go wrong with a scene, found before the table changes: each object's spawner
    and warnings about placements that may not be what was meant; SceneError with every problem found.

    Dataset objects are rebuilt here, and all objects are placed on a table in a scratch world with the
    collision shapes the physics will use, to find objects off the table or inside each other.
    """
    spawners = [_spawner(scene.dataset_dir, obj) for obj in scene.objects]
    client = p.connect(p.DIRECT)
    try:
        make_table(client)
        bodies = {obj.name: spawn(client) for obj, spawn in zip(scene.objects, spawners, strict=True)}
        errors, warnings = _placement_problems(client, scene, bodies)
    except p.error as err:
        raise SceneError(f"pybullet cannot build the scene: {err}") from err
    finally:
        p.disconnect(client)
    if errors:
        raise SceneError("; ".join(errors))
    return spawners, warnings


def _spawner(dataset_dir: str | None, obj: SceneObject) -> Spawner:
    """A primitive, or a SimSNARE object rebuilt from the dataset's objects.json (rebuilt here, once)."""
    if not obj.dataset_id:
        return partial(spawn_primitive, obj=obj)
    from .objects import spawn_object
    from .objects.catalogue import load_object

    if dataset_dir is None:
        raise SceneError(f"object {obj.name!r} names dataset_id {obj.dataset_id!r}, the scene no dataset_dir")
    if not (Path(dataset_dir) / "objects.json").is_file():
        raise SceneError(f"dataset_dir {dataset_dir} has no objects.json (object {obj.name!r})")
    try:
        model = load_object(dataset_dir, obj.dataset_id)
    except (OSError, KeyError, ValueError) as err:
        raise SceneError(f"object {obj.name!r}: {err.args[0] if err.args else err}") from err
    return lambda client: spawn_object(client, model, (obj.x, obj.y), obj.yaw)


def _placement_problems(client: int, scene: Scene, bodies: dict[str, int]) -> tuple[list[str], list[str]]:
    """Refusals (off the table, inside another object) and warnings (overhanging, nearly touching)."""
    errors, warnings = [], []
    low = np.array(TABLE_CENTRE) - np.array(TABLE_SIZE[:2]) / 2
    high = np.array(TABLE_CENTRE) + np.array(TABLE_SIZE[:2]) / 2
    table = f"the table spans x {low[0]:.2f}..{high[0]:.2f} m, y {low[1]:.2f}..{high[1]:.2f} m"
    for obj in scene.objects:
        aabb_low, aabb_high = _aabb(client, bodies[obj.name])
        if not (np.all(low <= (obj.x, obj.y)) and np.all((obj.x, obj.y) <= high)):
            errors.append(f"object {obj.name!r} at ({obj.x:.2f}, {obj.y:.2f}) is off the table ({table})")
        elif np.any(aabb_low[:2] < low) or np.any(aabb_high[:2] > high):
            warnings.append(f"object {obj.name!r} overhangs the table edge ({table}); it stays up only if "
                            "its centre of mass is over the table")
    for a, b in combinations(scene.objects, 2):
        points = p.getClosestPoints(bodies[a.name], bodies[b.name], NEAR_GAP_M, physicsClientId=client)
        gap = min((point[8] for point in points), default=math.inf)
        if gap < -OVERLAP_TOLERANCE_M:
            errors.append(f"objects {a.name!r} and {b.name!r} overlap by {-gap * 100:.1f} cm")
        elif gap < NEAR_GAP_M:
            warnings.append(f"objects {a.name!r} and {b.name!r} are {max(gap, 0.0) * 100:.1f} cm apart; "
                            "the segmenter may see them as one object")
    return errors, warnings


def _aabb(client: int, body: int) -> tuple[np.ndarray, np.ndarray]:
    """World axis-aligned box of a body and all its links."""
    boxes = [p.getAABB(body, link, physicsClientId=client)
             for link in range(-1, p.getNumJoints(body, physicsClientId=client))]
    return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)


__all__ = ["SimWorld", "WorldConfig", "Vantage", "MoveResult", "LoadedScene", "UnreachableError", "SceneObject",
           "Scene", "SceneError"]
