"""End-effector position task (report, Table 3)."""

from __future__ import annotations

import numpy as np

from taskprio.configuration import Configuration
from taskprio.tasks.task import Task

__all__ = ["PositionTask"]


class PositionTask(Task):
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
        """Desired cup position, m."""
        return self._target

    @target.setter
    def target(self, value: np.ndarray) -> None:
        self._target = self._vector("target", value)

    def compute_error(self, configuration: Configuration) -> np.ndarray:
        return self._target - configuration.ee_position

    def compute_jacobian(self, configuration: Configuration) -> np.ndarray:
        return configuration.jacobian[:3]
