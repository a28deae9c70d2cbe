"""Base orientation task: the heading of the Kobuki."""

from __future__ import annotations

import numpy as np

from taskprio.configuration import Configuration
from taskprio.kinematics.unicycle import angle_difference
from taskprio.tasks.task import TargetTask

__all__ = ["BaseOrientationTask"]


class BaseOrientationTask(TargetTask):
    """Turn the base to heading ``target`` (rad, world yaw about z down).

    Error ``wrap(theta_d - theta)``; Jacobian ``[0, 1, 0, 0, 0, 0]`` (the yaw rate ``w``).
    Only for robots with a base.
    """

    dim = 1
    target_size = 0
    target_label = "target heading"

    def compute_error(self, configuration: Configuration) -> np.ndarray:
        self._require_base(configuration)
        return np.array([angle_difference(self._target, configuration.q_list[2])])

    def compute_jacobian(self, configuration: Configuration) -> np.ndarray:
        self._require_base(configuration)
        J = np.zeros((1, configuration.robot.nv))
        J[0, 1] = 1.0
        return J

    def _require_base(self, configuration: Configuration) -> None:
        if not configuration.robot.has_base:
            raise ValueError(
                f"{self.name}: the robot {type(configuration.robot).__name__} has no mobile base"
            )
