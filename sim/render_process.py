"""Frames of a SimWorld rendered in a process of its own.

pybullet's TinyRenderer holds the GIL for the whole frame (90 ms at 640x480): rendered in the process that
steps the physics and serves the arm, each frame stalled the arm's goals, plans and results behind it. Here
the sim process only snapshots the world (joint angles, object poses) under its lock and waits on a socket,
GIL released, while a replica of the world in a child process poses itself the same way and renders.
"""

from __future__ import annotations

import os
import pickle
import signal
import socket
import subprocess
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import Connection

import numpy as np
import pybullet as p

from .camera import CameraSpec, Frame, render
from .geometry import Pose
from .panda import MOVABLE_JOINTS
from .scene import Scene
from .world import SimWorld

START_TIMEOUT_S = 60.0  # the child imports pybullet and builds the Panda and the scene's objects


@dataclass(frozen=True)
class WorldState:
    """What a frame shows: the scene (by version) and where everything in it is."""

    scene_version: int
    joints: dict[int, float]  # Panda joint index -> position, every movable joint (fingers too)
    poses: dict[str, tuple[tuple[float, ...], tuple[float, ...]]]  # object name -> (position, xyzw)
    bodies: dict[str, int]  # "table", "robot" and each object's name -> body id in the sim's world
    camera_pose: Pose


def snapshot(world: SimWorld) -> WorldState:
    """The world's state as one consistent moment (under its lock)."""
    with world.lock:
        robot = world.panda.body
        states = p.getJointStates(robot, MOVABLE_JOINTS, physicsClientId=world.client)
        joints = {j: s[0] for j, s in zip(MOVABLE_JOINTS, states, strict=True)}
        poses = {name: p.getBasePositionAndOrientation(body, physicsClientId=world.client)
                 for name, body in world.objects.items()}
        bodies = {"table": world.table, "robot": robot, **world.objects}
        return WorldState(world.scene_version, joints, poses, bodies, world.camera_pose())


class RenderProcess:
    """Renders a world's frames in a child process; a child that died is started again at the next frame.

    One caller at a time renders (a lock): the camera node's stream thread.
    """

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.child: subprocess.Popen | None = None
        self.conn: Connection | None = None
        self.sent_version = -1  # the scene version the child holds

    def capture(self, world: SimWorld, spec: CameraSpec, exposed: Callable[[Pose], None] | None = None) -> Frame:
        """A frame of the world as it is now, from its wrist camera; exposed(the camera's pose) is called once
        the state is taken, before the render: from then on the world may change without changing the frame."""
        with self.lock:
            with world.lock:
                state, scene = snapshot(world), world.scene
            if exposed is not None:
                exposed(state.camera_pose)
            return self.ask(scene, state.scene_version, state, spec)

    def prepare(self, world: SimWorld) -> None:
        """Build the world's scene in the child now, not at its first frame (SimSNARE objects take up to a
        second): the camera calls this as a scene loads, and while the arm moves (a child that died is
        started again then), so that no look waits for it."""
        with self.lock:
            with world.lock:
                scene, version = world.scene, world.scene_version
            if version != self.sent_version or not self.alive():
                self.ask(scene, version, None, None)

    def alive(self) -> bool:
        return self.conn is not None and self.child is not None and self.child.poll() is None

    def ask(self, scene: Scene, version: int, state: WorldState | None, spec: CameraSpec | None):
        """The child's reply: a frame of state, or None for no state; the scene goes along if it is new there."""
        if not self.alive():
            self.start()
        try:
            self.conn.send((scene if version != self.sent_version else None, state, spec))
            reply = self.conn.recv()
        except (EOFError, OSError) as err:
            self.stop()
            raise RuntimeError(f"the render process ended: {err}") from err
        if isinstance(reply, str):
            raise RuntimeError(f"the render process failed: {reply}")
        self.sent_version = version
        return reply

    def start(self) -> None:
        self.stop()
        ours, theirs = socket.socketpair()
        # The child imports this module from where the caller did, whatever PYTHONPATH said.
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(path for path in sys.path if path)}
        self.child = subprocess.Popen([sys.executable, "-m", __name__, str(theirs.fileno())], env=env,
                                      pass_fds=(theirs.fileno(),), stdin=subprocess.DEVNULL,
                                      stdout=subprocess.DEVNULL)
        theirs.close()
        self.conn = Connection(ours.detach())
        if not self.conn.poll(START_TIMEOUT_S) or self.conn.recv() != "ready":
            self.stop()
            raise RuntimeError(f"the render process did not start within {START_TIMEOUT_S:g} s")
        self.sent_version = -1

    def stop(self) -> None:
        if self.conn is not None:
            self.conn.close()  # the child's recv ends: it exits
            self.conn = None
        if self.child is not None:
            try:
                self.child.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                self.child.kill()
                self.child.wait()
            self.child = None

    def close(self) -> None:
        with self.lock:
            self.stop()


class Replica:
    """The child's world: the same table, Panda and objects, posed as each request says, never stepped."""

    def __init__(self) -> None:
        self.world = SimWorld()

    def load(self, scene: Scene) -> None:
        self.world.load_scene(scene, settle_seconds=0.0)

    def render(self, state: WorldState, spec: CameraSpec) -> Frame:
        world = self.world
        robot = world.panda.body
        for joint, position in state.joints.items():
            p.resetJointState(robot, joint, position, physicsClientId=world.client)
        for name, (position, orientation) in state.poses.items():
            p.resetBasePositionAndOrientation(world.objects[name], position, orientation,
                                              physicsClientId=world.client)
        frame = render(world.client, spec, state.camera_pose)
        here = {"table": world.table, "robot": robot, **world.objects}
        ids = np.full(max(here.values()) + 2, -1, np.int32)  # index -1 (background) maps to -1
        for name, body in here.items():
            ids[body] = state.bodies[name]
        return Frame(frame.rgb, frame.depth, ids[frame.segmentation], state.camera_pose)


def serve(conn: Connection) -> None:
    """Answer render requests until the sim process closes the socket."""
    replica = Replica()
    conn.send("ready")
    while True:
        try:
            scene, state, spec = conn.recv()
        except (EOFError, OSError, pickle.UnpicklingError):
            return
        try:
            if scene is not None:
                replica.load(scene)
            conn.send(None if state is None else replica.render(state, spec))
        except Exception as err:  # a scene this world cannot build, a pose out of range: the caller says so
            conn.send(f"{type(err).__name__}: {err}")


def main() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C reaches the whole group: the sim process ends us
    serve(Connection(int(sys.argv[1])))


if __name__ == "__main__":
    main()
