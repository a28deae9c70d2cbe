"""A textbook implementation of Algorithm 2, kept as an independent reference.

Written straight from the formulas with ``np.linalg.pinv`` and explicit inverses, without
any of :class:`~taskprio.priority.TaskPriority`'s shortcuts. Tests compare the two; the
benchmark times both.
"""

from __future__ import annotations

import numpy as np

from taskprio.configuration import Configuration
from taskprio.robots.model import RobotModel
from taskprio.tasks.task import Task

__all__ = ["textbook_step"]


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
        conf = Configuration(robot, q)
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
