"""State estimation of a mission run: the base pose from one
:class:`~taskprio.navigation.estimator.StateEstimator` (dead reckoning or SLAM), the arm
joints as measured, and the frames built on them.

Frames: world NED (x north, y east, z down); the base frame ``R`` (x forward, y right, z
down); the arm frame ``A`` (the arm's mount, yawed by ``arm_mount_yaw``). Lengths in m,
angles in rad.
"""

from __future__ import annotations

import math

import numpy as np

from taskprio.interface import RobotInterface
from taskprio.navigation.dead_reckoning import DeadReckoning
from taskprio.navigation.estimator import StateEstimator
from taskprio.robots import TurtlebotSwiftPro

__all__ = ["StateEstimation"]


class StateEstimation:
    """What the mission believes of the robot's state, updated once per control tick.

    Args:
        robot: where the joint states come from.
        whole: kinematic model of the whole robot (world NED).
        estimator: the base pose estimator (it gets its first reading here).
    """

    def __init__(self, robot: RobotInterface, whole: TurtlebotSwiftPro,
                 estimator: StateEstimator) -> None:
        self.robot = robot
        self.whole = whole
        self.estimator = estimator
        estimator.update(robot.wheel_joint_positions(), robot.time)
        self._arm_q = robot.arm_joint_positions()

    @classmethod
    def dead_reckoning(cls, robot: RobotInterface, whole: TurtlebotSwiftPro,
                       start_pose: tuple[float, float, float]) -> StateEstimation:
        """Dead reckoning (exact arcs, eq. 25) from ``start_pose``."""
        return cls(robot, whole, DeadReckoning(robot.params, initial_pose=start_pose,
                                               method="exact"))

    def use(self, estimator: StateEstimator) -> None:
        """Estimate the base pose with ``estimator`` from now on (e.g. SLAM for mission I;
        the caller has fed it its first reading)."""
        self.estimator = estimator

    def update(self) -> None:
        """Read the joint states and advance the estimator (once per control tick)."""
        robot = self.robot
        self.estimator.update(robot.wheel_joint_positions(), robot.time)
        self._arm_q = robot.arm_joint_positions()

    @property
    def base_pose(self) -> np.ndarray:
        """Estimated base pose ``[x, y, theta]`` (world NED)."""
        return self.estimator.pose

    @property
    def arm_q(self) -> np.ndarray:
        """Measured arm joints, rad."""
        return self._arm_q

    @property
    def q(self) -> np.ndarray:
        """Estimated whole-robot configuration ``[x, y, theta, q1..q4]``."""
        return np.concatenate([self.base_pose, self._arm_q])

    def ee_position(self) -> np.ndarray:
        """Estimated cup position in the world (base estimate + forward kinematics)."""
        return self.whole.ee_position(self.q)

    def ee_yaw(self) -> float:
        """Estimated cup yaw in the world, rad."""
        return self.whole.ee_yaw(self.q)

    def world_to_arm(self, p_world: np.ndarray) -> np.ndarray:
        """A world point in the arm frame ``A`` of the current (estimated) base pose."""
        T = self.whole.arm_frame(self.q)
        return T[:3, :3].T @ (np.asarray(p_world, dtype=float) - T[:3, 3])

    def arm_to_world(self, p_arm: np.ndarray) -> np.ndarray:
        """A point of the arm frame ``A`` in the world."""
        T = self.whole.arm_frame(self.q)
        return T[:3, :3] @ np.asarray(p_arm, dtype=float) + T[:3, 3]

    def base_to_world(self, p_base: np.ndarray) -> np.ndarray:
        """A point of the base frame ``R`` (x forward, y right, z down) in the world."""
        x, y, th = self.base_pose
        c, s = math.cos(th), math.sin(th)
        px, py, pz = (float(v) for v in p_base)
        return np.array([x + c * px - s * py, y + s * px + c * py, pz])
