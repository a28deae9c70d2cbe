"""A textbook implementation of Algorithm 2, kept as an independent reference.

Written straight from the formulas, without any of :class:`~taskprio.priority.TaskPriority`'s
shortcuts: ``np.linalg.pinv`` and explicit inverses for the solve, and Jacobians composed as
in the textbook, from 4 x 4 DH matrices (Algorithm 1) with ``np.cross`` for the base columns
and 3 x 3 rotations for the arm's. Tests compare the two; the benchmark times both.
"""

from __future__ import annotations

import numpy as np

from taskprio.configuration import Configuration
from taskprio.kinematics.swiftpro import arm_ee_jacobian
from taskprio.robots.model import RobotModel
from taskprio.tasks.task import Task

__all__ = ["TextbookConfiguration", "textbook_step"]


class TextbookConfiguration(Configuration):
    """A :class:`Configuration` whose whole-robot Jacobians are built the textbook way."""

    __slots__ = ()

    def _base_columns(self, point: np.ndarray) -> np.ndarray:
        robot = self.robot
        q = self.q
        base = np.eye(4)
        base[:2, 3] = q[:2]
        frames = robot.base_chain.transforms([q[2], 0.0], base)
        cols = []
        for i, revolute in enumerate(robot.base_chain.revolute):
            z, o = frames[i][:3, 2], frames[i][:3, 3]
            cols.append(np.r_[np.cross(z, point - o), z] if revolute else np.r_[z, 0, 0, 0])
        return np.column_stack([cols[1], cols[0]])  # [v, w]

    @property
    def jacobian(self) -> np.ndarray:
        robot = self.robot
        if not robot.has_base:
            return robot.jacobian(self.q)
        R = robot.arm_frame(self.q)[:3, :3]
        J_arm = arm_ee_jacobian(self.q[3:], robot.params.arm)
        rot = np.zeros((6, 6))
        rot[:3, :3] = R
        rot[3:, 3:] = R
        return np.hstack([self._base_columns(self.ee_position), rot @ J_arm])

    def point_jacobian(self, point: str) -> np.ndarray:
        if point == "ee":
            return self.jacobian[:3]
        robot = self.robot
        if not robot.has_base:
            return robot.point_jacobian(self.q, point)
        J = np.zeros((3, robot.nv))
        J[:, :2] = self._base_columns(self.point_position(point))[:3]
        return J


def textbook_step(
    robot: RobotModel,
    tasks: list[Task],
    q: np.ndarray,
    damping: float,
    max_velocity: np.ndarray,
    weights: np.ndarray | None = None,
) -> np.ndarray:
    """Algorithm 2 (projector corrected), constant DLS damping, weighting, Algorithm 3.

    Uses the activation that each task computes, so set-based tasks advance their state just
    as they do in the fast solver.
    """
    n = robot.nv
    W_inv = np.eye(n) if weights is None else np.linalg.inv(np.diag(weights))
    zeta = np.zeros(n)
    P = np.eye(n)
    for task in tasks:
        conf = TextbookConfiguration(robot, q)
        a = task.compute_activation(conf)
        if a == 0:
            continue
        J = task.compute_jacobian(conf)
        xdot = a * task.desired_velocity(task.compute_error(conf))
        Jbar = J @ P
        m = Jbar.shape[0]
        J_dls = W_inv @ Jbar.T @ np.linalg.inv(Jbar @ W_inv @ Jbar.T + damping**2 * np.eye(m))
        W_isqrt = np.sqrt(W_inv)
        J_pinv = W_isqrt @ np.linalg.pinv(Jbar @ W_isqrt, rcond=1e-10)
        zeta = zeta + J_dls @ (xdot - J @ zeta)
        P = P - J_pinv @ Jbar
    s = np.max(np.abs(zeta) / max_velocity)
    if s > 1:
        zeta = zeta / s
    return zeta
