"""The Franka Panda from pybullet_data: inverse kinematics to a link pose, and collision-checked motions."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p
import pybullet_data

from snare_ros.constants import PHYSICS_HZ

from .geometry import Pose

ARM_JOINTS = tuple(range(7))
FINGER_JOINTS = (9, 10)
MOVABLE_JOINTS = ARM_JOINTS + FINGER_JOINTS  # every other joint of panda.urdf is fixed
HAND_LINK = 8
REST_POSTURE = (0.0, -0.6, 0.0, -2.4, 0.0, 1.9, 0.785)
MAX_JOINT_SPEED = 1.0


class UnreachableError(Exception):
    """The arm cannot bring the link to the goal within tolerance, or only through a collision."""


@dataclass(frozen=True)
class IkTolerance:
    position_m: float = 0.01
    orientation_deg: float = 2.0


class Panda:
    """Position-controlled Panda mounted at the world origin."""

    def __init__(self, client: int) -> None:
        self.client = client
        self.body = p.loadURDF(f"{pybullet_data.getDataPath()}/franka_panda/panda.urdf", useFixedBase=True,
                               flags=p.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT, physicsClientId=client)
        info = [p.getJointInfo(self.body, j, physicsClientId=client) for j in ARM_JOINTS]
        self.lower = np.array([i[8] for i in info])
        self.upper = np.array([i[9] for i in info])
        self.set_joints(REST_POSTURE)
        for j in FINGER_JOINTS:
            p.resetJointState(self.body, j, 0.04, physicsClientId=client)

    def joints(self) -> np.ndarray:
        states = p.getJointStates(self.body, ARM_JOINTS, physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def set_joints(self, q) -> None:
        """Teleport the arm (for planning checks and resets), and hold it there."""
        for j, v in zip(ARM_JOINTS, q, strict=True):
            p.resetJointState(self.body, j, float(v), physicsClientId=self.client)
        self.command(q)

    def command(self, q) -> None:
        """Position targets for the joint controllers; physics steps carry them out."""
        p.setJointMotorControlArray(self.body, ARM_JOINTS, p.POSITION_CONTROL, targetPositions=list(q),
                                    forces=[87.0] * 4 + [12.0] * 3, positionGains=[0.3] * 7,
                                    physicsClientId=self.client)
        p.setJointMotorControlArray(self.body, FINGER_JOINTS, p.POSITION_CONTROL, targetPositions=[0.04, 0.04],
                                    forces=[20.0, 20.0], physicsClientId=self.client)

    def link_pose(self, link: int = HAND_LINK) -> Pose:
        state = p.getLinkState(self.body, link, computeForwardKinematics=True, physicsClientId=self.client)
        return Pose.of(state[4], state[5])

    def solve_ik(self, goal: Pose, tolerance: IkTolerance, link: int = HAND_LINK) -> np.ndarray:
        """Joint angles that bring link to goal, refined from several seeds; raises UnreachableError."""
        start = self.joints()
        best, best_err = None, (np.inf, np.inf)
        try:
            for seed in (start, np.array(REST_POSTURE)):
                self.set_joints(seed)
                for _ in range(8):
                    q = np.array(p.calculateInverseKinematics(
                        self.body, link, goal.position.tolist(), goal.orientation.tolist(),
                        lowerLimits=self.lower.tolist() + [0.0, 0.0], upperLimits=self.upper.tolist() + [0.04] * 2,
                        jointRanges=(self.upper - self.lower).tolist() + [0.04] * 2,
                        restPoses=list(REST_POSTURE) + [0.04] * 2, maxNumIterations=200,
                        residualThreshold=1e-5, physicsClientId=self.client)[:7])
                    q = np.clip(q, self.lower, self.upper)
                    self.set_joints(q)
                    err = self.link_pose(link).distance_to(goal)
                    if err[0] < best_err[0] or (err[0] == best_err[0] and err[1] < best_err[1]):
                        best, best_err = q, err
                    if err[0] <= tolerance.position_m / 4 and err[1] <= tolerance.orientation_deg / 4:
                        break
                if best_err[0] <= tolerance.position_m and best_err[1] <= tolerance.orientation_deg:
                    return best
        finally:
            self.set_joints(start)
        raise UnreachableError(f"inverse kinematics leaves {best_err[0] * 100:.1f} cm and {best_err[1]:.1f} deg "
                          f"of error (tolerance {tolerance.position_m * 100:.1f} cm, "
                          f"{tolerance.orientation_deg:.1f} deg)")

    def plan(self, goal_q: np.ndarray, obstacles: list[int], clearance_m: float = 0.01) -> list[np.ndarray]:
        """Joint-space waypoints from here to goal_q at the speed limit, each checked against obstacles."""
        start = self.joints()
        steps = max(2, int(np.ceil(np.abs(goal_q - start).max() / MAX_JOINT_SPEED * PHYSICS_HZ)))
        path = [start + (goal_q - start) * t for t in np.linspace(0.0, 1.0, steps)]
        try:
            for i in range(0, steps, max(1, steps // 30)):
                self._check_clear(path[i], obstacles, clearance_m)
            self._check_clear(path[-1], obstacles, clearance_m)
        finally:
            self.set_joints(start)
        return path

    def _check_clear(self, q: np.ndarray, obstacles: list[int], clearance_m: float) -> None:
        self.set_joints(q)
        for body in obstacles:
            hits = p.getClosestPoints(self.body, body, clearance_m, physicsClientId=self.client)
            touching = [h for h in hits if h[3] > 0]
            if touching:
                link = p.getJointInfo(self.body, touching[0][3], physicsClientId=self.client)[12].decode()
                raise UnreachableError(f"the motion would bring {link} within {clearance_m * 100:.0f} cm of an "
                                  f"obstacle (body {body})")
