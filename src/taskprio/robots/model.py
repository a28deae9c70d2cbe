"""The common shape of a kinematic robot model (arm alone or whole mobile manipulator)."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from taskprio.revision import bump
from taskprio.validation import check_scalar, check_vector, short_repr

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
                raise ValueError(f"unknown joint {short_repr(joint)}; arm joints are {list(names)}")
            return names.index(joint)
        if isinstance(joint, bool) or not isinstance(joint, int | np.integer):
            raise ValueError(
                f"joint must be a name {list(names)} or an index 0..3, got {short_repr(joint)}"
            )
        if not 0 <= int(joint) < len(self.arm_q_index):
            raise ValueError(f"joint index {joint} out of range 0..{len(self.arm_q_index) - 1}")
        return int(joint)

    # -------------------------------------------------------------- kinematics
    # Every public method checks its inputs once (check_vector: shape, finiteness) and
    # calls the matching unchecked kernel ``_name``, which subclasses implement. Callers that
    # have checked ``q`` already (Configuration, the controller's hot path) call the kernels.
    def ee_position(self, q: object) -> np.ndarray:
        """Tip of the suction cup, shape (3,), m, in the model's reference frame.

        Raises:
            ValueError: ``q`` is not ``nq`` finite numbers (the message names the entries).
        """
        return self._ee_position(self.check_configuration(q))

    def ee_yaw(self, q: object) -> float:
        """Yaw of the cup about the reference z axis (down), rad, not wrapped.

        Raises:
            ValueError: a bad ``q``, or angles so large that their sum overflows.
        """
        return self._finite_yaw(self.check_configuration(q))

    def jacobian(self, q: object) -> np.ndarray:
        """Geometric Jacobian of the cup, 6 x nv, rows ``[vx, vy, vz, wx, wy, wz]``.

        Raises:
            ValueError: a bad ``q``.
        """
        return self._jacobian(self.check_configuration(q))

    def link_positions(self, q: object) -> np.ndarray:
        """Points along the robot, shape (k, 3), from the base to the cup tip, m.

        Raises:
            ValueError: a bad ``q``.
        """
        return self._link_positions(self.check_configuration(q))

    def point_position(self, q: object, point: str) -> np.ndarray:
        """Position of a named point (one of :attr:`points`), shape (3,), m.

        Raises:
            ValueError: a bad ``q`` or an unknown point.
        """
        q = self.check_configuration(q)
        self._check_point(point)
        return self._point_position(q, point)

    def point_jacobian(self, q: object, point: str) -> np.ndarray:
        """Linear Jacobian of a named point, 3 x nv.

        Raises:
            ValueError: a bad ``q`` or an unknown point.
        """
        q = self.check_configuration(q)
        self._check_point(point)
        return self._point_jacobian(q, point)

    def integrate(self, q: object, zeta: object, dt: float) -> np.ndarray:
        """Configuration after applying ``zeta`` for ``dt`` seconds (``dt >= 0``).

        Raises:
            ValueError: a bad ``q``, ``zeta`` or ``dt``, or a result too large to represent.
        """
        q, zeta, dt = self._check_step(q, zeta, dt)
        return self._integrate(q, zeta, dt)

    def ee_pose(self, q: object) -> np.ndarray:
        """Pose of the cup, 4 x 4: the cup's z axis points down, its x axis at ``ee_yaw``.

        Raises:
            ValueError: a bad ``q``.
        """
        q = self.check_configuration(q)
        yaw = self._finite_yaw(q)
        c, s = math.cos(yaw), math.sin(yaw)
        T = np.eye(4)
        T[:2, :2] = [[c, -s], [s, c]]
        T[:3, 3] = self._ee_position(q)
        return T

    # -------------------------------------------------------------- kernels (unchecked)
    @abstractmethod
    def _ee_position(self, q: np.ndarray) -> np.ndarray:
        """:meth:`ee_position` for a checked ``q``."""

    @abstractmethod
    def _ee_yaw(self, q: np.ndarray) -> float:
        """:meth:`ee_yaw` for a checked ``q`` (may overflow to inf for absurd angles)."""

    @abstractmethod
    def _jacobian(self, q: np.ndarray) -> np.ndarray:
        """:meth:`jacobian` for a checked ``q``."""

    @abstractmethod
    def _link_positions(self, q: np.ndarray) -> np.ndarray:
        """:meth:`link_positions` for a checked ``q``."""

    @abstractmethod
    def _point_position(self, q: np.ndarray, point: str) -> np.ndarray:
        """:meth:`point_position` for a checked ``q`` and a known point."""

    @abstractmethod
    def _point_jacobian(self, q: np.ndarray, point: str) -> np.ndarray:
        """:meth:`point_jacobian` for a checked ``q`` and a known point."""

    @abstractmethod
    def _integrate(self, q: np.ndarray, zeta: np.ndarray, dt: float) -> np.ndarray:
        """:meth:`integrate` for checked inputs; ``ValueError`` if the result overflows."""

    # -------------------------------------------------------------- helpers
    def _check_step(self, q: object, zeta: object, dt: object) -> tuple[np.ndarray, np.ndarray,
                                                                         float]:
        q = self.check_configuration(q)
        zeta = self.check_velocity(zeta)
        dt = check_scalar("time step dt", dt)
        if dt < 0:
            raise ValueError(f"time step dt must be >= 0, got {dt!r}")
        return q, zeta, dt

    def _finite_yaw(self, q: np.ndarray) -> float:
        yaw = self._ee_yaw(q)
        if not math.isfinite(yaw):
            raise ValueError(f"cup yaw overflows for configuration q {short_repr(q)} "
                             "(angles too large to compute with)")
        return yaw

    def _check_point(self, point: str) -> None:
        if not isinstance(point, str) or point not in self.points:
            raise ValueError(f"unknown point {short_repr(point)}; known points: "
                             f"{list(self.points)}")
