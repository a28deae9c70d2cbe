"""Joint position task: one arm joint to a desired angle (report, Table 3)."""

from __future__ import annotations

import numpy as np

from taskprio.configuration import Configuration
from taskprio.tasks.task import TargetTask

__all__ = ["JointPositionTask"]


class JointPositionTask(TargetTask):
    """Drive arm joint ``joint`` (name ``"q1".."q4"`` or index 0..3) to ``target`` (rad).

    Error ``target - q_i``; the Jacobian is a single 1 in the joint's column of ``zeta``.
    """

    dim = 1

    def __init__(
        self,
        joint: int | str,
        target: float,
        gain: float | np.ndarray = 1.0,
        feedforward: np.ndarray | None = None,
        name: str | None = None,
    ) -> None:
        self.joint = joint
        super().__init__(target, gain, feedforward, name or f"JointPosition[{joint}]")

    def compute_error(self, configuration: Configuration) -> np.ndarray:
        robot = configuration.robot
        i = robot.arm_q_index[robot.joint_index(self.joint)]
        return np.array([self._target - configuration.q_list[i]])

    def compute_jacobian(self, configuration: Configuration) -> np.ndarray:
        robot = configuration.robot
        J = np.zeros((1, robot.nv))
        J[0, robot.arm_v_index[robot.joint_index(self.joint)]] = 1.0
        return J
