"""End-effector position task (report, Table 3)."""

from __future__ import annotations

import numpy as np

from taskprio.configuration import Configuration
from taskprio.tasks.task import TargetTask

__all__ = ["PositionTask"]


class PositionTask(TargetTask):
    """Drive the cup tip to ``target`` (m, the robot's reference frame: world NED for the
    whole robot, arm frame for the arm alone). Error ``target - p``, Jacobian ``J_v`` (3 rows).

    Example:
        >>> import numpy as np
        >>> from taskprio.robots import turtlebot_swiftpro
        >>> from taskprio.configuration import Configuration
        >>> task = PositionTask([1.0, 0.0, -0.2], gain=1.0)
        >>> conf = Configuration(turtlebot_swiftpro(), np.zeros(7))
        >>> task.compute_error(conf).round(3).tolist()
        [0.949, 0.228, 0.176]
    """

    dim = 3
    target_size = 3

    def compute_error(self, configuration: Configuration) -> np.ndarray:
        return self._target - configuration.ee_position

    def compute_jacobian(self, configuration: Configuration) -> np.ndarray:
        return configuration.jacobian[:3]
