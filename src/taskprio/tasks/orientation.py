"""End-effector orientation task: the yaw of the vertical suction cup."""

from __future__ import annotations

import numpy as np

from taskprio.configuration import Configuration
from taskprio.kinematics.unicycle import angle_difference
from taskprio.tasks.task import TargetTask

__all__ = ["OrientationTask"]


class OrientationTask(TargetTask):
    """Turn the cup to ``target_yaw`` (rad, about the reference z axis, down).

    The Swift Pro keeps the cup vertical, so its orientation is a yaw alone; the report's
    quaternion error ``w eps_d - w_d eps - eps x eps_d`` reduces to the wrapped yaw difference.
    The Jacobian is the angular-z row of the cup Jacobian.
    """

    dim = 1
    target_size = 0
    target_label = "target yaw"

    def __init__(
        self,
        target_yaw: float,
        gain: float | np.ndarray = 1.0,
        feedforward: np.ndarray | None = None,
        name: str | None = None,
    ) -> None:
        super().__init__(target_yaw, gain, feedforward, name)

    def compute_error(self, configuration: Configuration) -> np.ndarray:
        return np.array([angle_difference(self._target, configuration.ee_yaw)])

    def compute_jacobian(self, configuration: Configuration) -> np.ndarray:
        return configuration.jacobian[5:6]
