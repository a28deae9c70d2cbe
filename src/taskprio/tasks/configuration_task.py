"""End-effector configuration task: position and yaw together (report, Table 3)."""

from __future__ import annotations

import math

import numpy as np

from taskprio.configuration import Configuration
from taskprio.kinematics.unicycle import angle_difference
from taskprio.tasks.task import TargetTask
from taskprio.validation import check_scalar, short_repr

__all__ = ["ConfigurationTask"]

_ROWS = [0, 1, 2, 5]


class ConfigurationTask(TargetTask):
    """Drive the cup to ``target = [x, y, z, yaw]`` (m, m, m, rad).

    Rows: the three linear rows and the angular-z row of the cup Jacobian (the cup stays
    vertical, so the roll and pitch rows of a 6-D configuration task are identically zero and
    are left out). Error ``[p_d - p, wrap(yaw_d - yaw)]``.

    With ``yaw_blend = (far, near)`` (m) the orientation row *gives way early and is
    corrected later* (the report's conclusion), without a second task: the fourth row is
    the blend ``alpha * yaw + (1 - alpha) * q4`` of the cup yaw and the wrist joint, with
    error ``alpha * wrap(yaw_d - yaw) + (1 - alpha) * (0 - q4)`` and Jacobian
    ``alpha * J_yaw + (1 - alpha) * e_q4``. ``alpha`` rises smoothly (smoothstep) from 0
    while the cup is ``far`` or more from the target position to 1 once it is within
    ``near``: far away the row keeps the wrist mid-range instead of holding the yaw with q4
    against its limit while the base turns; close in it becomes the yaw row again. ``alpha``
    is a schedule (its own derivative is not in the Jacobian), as an activation function is.
    """

    dim = 4
    target_size = 4
    target_label = "target [x, y, z, yaw]"

    def __init__(self, target: np.ndarray, gain: float | np.ndarray = 1.0,
                 feedforward: np.ndarray | None = None, name: str | None = None,
                 yaw_blend: tuple[float, float] | None = None) -> None:
        super().__init__(target, gain, feedforward, name)
        if yaw_blend is not None:
            try:
                far, near = (check_scalar(f"{self.name}: yaw_blend", v) for v in yaw_blend)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"{self.name}: yaw_blend must be two finite numbers "
                                 f"(far, near), got {short_repr(yaw_blend)}") from exc
            if not 0.0 <= near < far:
                raise ValueError(f"{self.name}: yaw_blend must be (far, near) with "
                                 f"0 <= near < far, got {short_repr(yaw_blend)}")
            yaw_blend = (far, near)
        self.yaw_blend = yaw_blend
        self.alpha = 1.0

    def blend(self, configuration: Configuration) -> float:
        """``alpha`` at this configuration (1 without ``yaw_blend``)."""
        if self.yaw_blend is None:
            return 1.0
        far, near = self.yaw_blend
        d = self._target[:3] - configuration.ee_position
        e = math.sqrt(float(d @ d))
        s = min(1.0, max(0.0, (far - e) / (far - near)))
        return s * s * (3.0 - 2.0 * s)

    def compute_error(self, configuration: Configuration) -> np.ndarray:
        e = np.empty(4)
        e[:3] = self._target[:3] - configuration.ee_position
        yaw_err = angle_difference(float(self._target[3]), configuration.ee_yaw)
        a = self.alpha = self.blend(configuration)
        e[3] = yaw_err if a == 1.0 else a * yaw_err - (1.0 - a) * float(configuration.q[-1])
        return e

    def compute_jacobian(self, configuration: Configuration) -> np.ndarray:
        J = configuration.jacobian[_ROWS]
        a = self.blend(configuration)
        if a == 1.0:
            return J
        J = J.copy()
        J[3] *= a
        J[3, -1] += 1.0 - a  # the wrist joint q4 is the last column (arm or whole robot)
        return J
