"""A robot configuration with its kinematic quantities computed once and cached.

The controller evaluates forward kinematics and Jacobians once per step and hands the same
:class:`Configuration` to every task (the shape of mink's and pink's configuration objects).
"""

from __future__ import annotations

import numpy as np

from taskprio.robots.model import RobotModel

__all__ = ["Configuration"]


class Configuration:
    """``q`` of a :class:`~taskprio.robots.model.RobotModel` and what tasks read from it.

    Args:
        robot: the kinematic model.
        q: configuration (shape ``(robot.nq,)``); validated, so a wrong shape or a NaN raises
            ``ValueError`` naming the problem.
    """

    __slots__ = ("_cache", "q", "robot")

    def __init__(self, robot: RobotModel, q: object) -> None:
        self.robot = robot
        self.q = robot.check_configuration(q)
        self._cache: dict[object, object] = {}

    def _get(self, key: object, compute):  # type: ignore[no-untyped-def]
        try:
            return self._cache[key]
        except KeyError:
            value = self._cache[key] = compute()
            return value

    @property
    def ee_position(self) -> np.ndarray:
        """Cup tip position, shape (3,), m (world frame for the whole robot)."""
        return self._get("ee_position", lambda: self.robot.ee_position(self.q))

    @property
    def ee_yaw(self) -> float:
        """Cup yaw about z (down), rad."""
        return self._get("ee_yaw", lambda: self.robot.ee_yaw(self.q))

    @property
    def jacobian(self) -> np.ndarray:
        """Cup Jacobian, 6 x nv."""
        return self._get("jacobian", lambda: self.robot.jacobian(self.q))

    def point_position(self, point: str) -> np.ndarray:
        """Position of a named point of the robot (``"ee"``, ``"base"``), m."""
        if point == "ee":
            return self.ee_position
        return self._get(("pos", point), lambda: self.robot.point_position(self.q, point))

    def point_jacobian(self, point: str) -> np.ndarray:
        """Linear Jacobian of a named point, 3 x nv."""
        if point == "ee":
            return self.jacobian[:3]
        return self._get(("jac", point), lambda: self.robot.point_jacobian(self.q, point))
