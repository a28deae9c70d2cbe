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
        q: configuration (shape ``(robot.nq,)``); validated once here, so a wrong shape or a
            NaN raises ``ValueError`` naming the problem. The cached quantities come from the
            robot's unchecked kernels (``robot._ee_position`` ...): ``q`` is not checked again.
    """

    __slots__ = ("_jacobian", "_points", "_position", "_yaw", "q", "q_list", "robot")

    def __init__(self, robot: RobotModel, q: object) -> None:
        self.robot = robot
        self.q = robot.check_configuration(q)
        #: ``q`` as Python floats (indexing a list is much cheaper than a numpy array).
        self.q_list: list[float] = self.q.tolist()
        self._position: np.ndarray | None = None
        self._yaw: float | None = None
        self._jacobian: np.ndarray | None = None
        self._points: dict[tuple[str, str], np.ndarray] = {}

    @property
    def ee_position(self) -> np.ndarray:
        """Cup tip position, shape (3,), m (world frame for the whole robot)."""
        if self._position is None:
            self._position = self.robot._ee_position(self.q)
        return self._position

    @property
    def ee_yaw(self) -> float:
        """Cup yaw about z (down), rad."""
        if self._yaw is None:
            self._yaw = self.robot._finite_yaw(self.q)
        return self._yaw

    @property
    def jacobian(self) -> np.ndarray:
        """Cup Jacobian, 6 x nv."""
        if self._jacobian is None:
            self._jacobian = self.robot._jacobian(self.q)
        return self._jacobian

    def point_position(self, point: str) -> np.ndarray:
        """Position of a named point of the robot (``"ee"``, ``"base"``), m."""
        if point == "ee":
            return self.ee_position
        key = ("pos", point)
        value = self._points.get(key)
        if value is None:
            robot = self.robot
            if type(point) is not str or point not in robot.points:
                robot._check_point(point)  # raises, naming the known points
            value = self._points[key] = robot._point_position(self.q, point)
        return value

    def point_jacobian(self, point: str) -> np.ndarray:
        """Linear Jacobian of a named point, 3 x nv."""
        if point == "ee":
            return self.jacobian[:3]
        key = ("jac", point)
        value = self._points.get(key)
        if value is None:
            robot = self.robot
            if type(point) is not str or point not in robot.points:
                robot._check_point(point)
            value = self._points[key] = robot._point_jacobian(self.q, point)
        return value
