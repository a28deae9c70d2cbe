"""End-effector configuration task: position and yaw together (report, Table 3)."""

from __future__ import annotations

import numpy as np

from taskprio.configuration import Configuration
from taskprio.kinematics.unicycle import wrap_angle
from taskprio.tasks.task import Task

__all__ = ["ConfigurationTask"]

_ROWS = [0, 1, 2, 5]


class ConfigurationTask(Task):
    """Drive the cup to ``target = [x, y, z, yaw]`` (m, m, m, rad).

    Rows: the three linear rows and the angular-z row of the cup Jacobian (the cup stays
    vertical, so the roll and pitch rows of a 6-D configuration task are identically zero and
    are left out). Error ``[p_d - p, wrap(yaw_d - yaw)]``.
    """

    dim = 4

    def __init__(
        self,
        target: np.ndarray,
        gain: float | np.ndarray = 1.0,
        feedforward: np.ndarray | None = None,
        name: str | None = None,
    ) -> None:
        super().__init__(gain, feedforward, name)
        self.target = target  # type: ignore[assignment]

    @property
    def target(self) -> np.ndarray:
        """Desired ``[x, y, z, yaw]``."""
        return self._target

    @target.setter
    def target(self, value: np.ndarray) -> None:
        self._target = self._vector("target [x, y, z, yaw]", value)

    def compute_error(self, configuration: Configuration) -> np.ndarray:
        e = np.empty(4)
        e[:3] = self._target[:3] - configuration.ee_position
        e[3] = wrap_angle(self._target[3] - configuration.ee_yaw)
        return e

    def compute_jacobian(self, configuration: Configuration) -> np.ndarray:
        return configuration.jacobian[_ROWS]
