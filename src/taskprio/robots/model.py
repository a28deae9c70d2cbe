"""The common shape of a kinematic robot model (arm alone or whole mobile manipulator)."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from taskprio.revision import bump
from taskprio.validation import check_vector

__all__ = ["JointLimits", "RobotModel", "check_vector"]


class JointLimits(NamedTuple):
    """Position limits of the arm joints ``q1..q4``, rad (unpacks as ``lower, upper``)."""

    lower: np.ndarray
    upper: np.ndarray


class RobotModel(ABC):
    """Kinematics of a robot: forward kinematics, Jacobians and integration.

    Attributes:
        nq: size of the configuration ``q``.
        nv: size of the quasi-velocity ``zeta`` (columns of every Jacobian).
        config_names, velocity_names: names of the entries of ``q`` and ``zeta``.
        arm_q_index: indices of ``q1..q4`` in ``q``.
        arm_v_index: indices of ``dq1..dq4`` in ``zeta``.
        joint_limits: limits of the arm joints.
        max_velocity: default per-DOF speed limits for velocity scaling, shape (nv,).
        points: names accepted by :meth:`point_position` and :meth:`point_jacobian`.
    """

    nq: int
    nv: int
    config_names: tuple[str, ...]
    velocity_names: tuple[str, ...]
    arm_q_index: tuple[int, ...]
    arm_v_index: tuple[int, ...]
    joint_limits: JointLimits
    max_velocity: np.ndarray
    points: tuple[str, ...] = ("ee", "base")
    has_base: bool = False

    def __setattr__(self, name: str, value: object) -> None:
        object.__setattr__(self, name, value)
        if name[0] != "_":  # a parameter changed: compiled controllers repack
            bump()

    # -------------------------------------------------------------- validation
    def check_configuration(self, q: object) -> np.ndarray:
        """``q`` as a float array of shape (nq,); ``ValueError`` naming the problem otherwise."""
        return check_vector("configuration q", q, self.nq, self.config_names)

    def check_velocity(self, zeta: object) -> np.ndarray:
        """``zeta`` as a float array of shape (nv,); ``ValueError`` otherwise."""
        return check_vector("velocity zeta", zeta, self.nv, self.velocity_names)

    def joint_index(self, joint: int | str) -> int:
        """Position ``0..3`` of an arm joint given by name (``"q2"``) or index (``1``)."""
        names = self.config_names[self.arm_q_index[0] :]
        if isinstance(joint, str):
            if joint not in names:
                raise ValueError(f"unknown joint {joint!r}; arm joints are {list(names)}")
            return names.index(joint)
        if isinstance(joint, bool) or not isinstance(joint, int | np.integer):
            raise ValueError(f"joint must be a name {list(names)} or an index 0..3, got {joint!r}")
        if not 0 <= int(joint) < len(self.arm_q_index):
            raise ValueError(f"joint index {joint} out of range 0..{len(self.arm_q_index) - 1}")
        return int(joint)

    # -------------------------------------------------------------- kinematics
    @abstractmethod
    def ee_position(self, q: np.ndarray) -> np.ndarray:
        """Tip of the suction cup, shape (3,), m, in the model's reference frame."""

    @abstractmethod
    def ee_yaw(self, q: np.ndarray) -> float:
        """Yaw of the cup about the reference z axis (down), rad."""

    @abstractmethod
    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Geometric Jacobian of the cup, 6 x nv, rows ``[vx, vy, vz, wx, wy, wz]``."""

    @abstractmethod
    def link_positions(self, q: np.ndarray) -> np.ndarray:
        """Points along the robot, shape (k, 3), from the base to the cup tip."""

    @abstractmethod
    def point_position(self, q: np.ndarray, point: str) -> np.ndarray:
        """Position of a named point (``"ee"``, ``"base"``), shape (3,)."""

    @abstractmethod
    def point_jacobian(self, q: np.ndarray, point: str) -> np.ndarray:
        """Linear Jacobian of a named point, 3 x nv."""

    @abstractmethod
    def integrate(self, q: np.ndarray, zeta: np.ndarray, dt: float) -> np.ndarray:
        """Configuration after applying ``zeta`` for ``dt`` seconds."""

    def ee_pose(self, q: np.ndarray) -> np.ndarray:
        """Pose of the cup, 4 x 4: the cup's z axis points down, its x axis at ``ee_yaw``."""
        yaw = self.ee_yaw(q)
        c, s = math.cos(yaw), math.sin(yaw)
        T = np.eye(4)
        T[:2, :2] = [[c, -s], [s, c]]
        T[:3, 3] = self.ee_position(q)
        return T

    def _check_point(self, point: str) -> None:
        if point not in self.points:
            raise ValueError(f"unknown point {point!r}; known points: {list(self.points)}")
