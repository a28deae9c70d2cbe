"""End-effector configuration task: position and yaw together (report, Table 3)."""

from __future__ import annotations

import numpy as np

from taskprio.configuration import Configuration
from taskprio.kinematics.unicycle import angle_difference
from taskprio.tasks.task import TargetTask

__all__ = ["ConfigurationTask"]

_ROWS = [0, 1, 2, 5]


class ConfigurationTask(TargetTask):
    """Drive the cup to ``target = [x, y, z, yaw]`` (m, m, m, rad).

    Rows: the three linear rows and the angular-z row of the cup Jacobian (the cup stays
    vertical, so the roll and pitch rows of a 6-D configuration task are identically zero and
    are left out). Error ``[p_d - p, wrap(yaw_d - yaw)]``.
    """

    dim = 4
    target_size = 4
    target_label = "target [x, y, z, yaw]"

    def compute_error(self, configuration: Configuration) -> np.ndarray:
        e = np.empty(4)
        e[:3] = self._target[:3] - configuration.ee_position
        e[3] = angle_difference(float(self._target[3]), configuration.ee_yaw)
        return e

    def compute_jacobian(self, configuration: Configuration) -> np.ndarray:
        return configuration.jacobian[_ROWS]
