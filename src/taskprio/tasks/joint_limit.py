"""Set-based joint-limit task, report eq. (14)-(18) with the release threshold corrected."""

from __future__ import annotations

import numpy as np

from taskprio.configuration import Configuration
from taskprio.tasks.task import Task
from taskprio.validation import check_scalar

__all__ = ["JointLimitTask"]

_ONE = np.ones(1)
_ONE.flags.writeable = False


class JointLimitTask(Task):
    """Keep arm joint ``joint`` inside ``[lower, upper]`` (rad).

    Activation with hysteresis (``docs/reference.md``, correction 2)::

        a = -1  when a == 0 and q >= upper - activation   (push down)
        a = +1  when a == 0 and q <= lower + activation   (push up)
        a =  0  when a == -1 and q <= upper - release
        a =  0  when a == +1 and q >= lower + release

    with ``release > activation``, so the task does not chatter between the two thresholds.
    While active, the desired joint velocity is ``a * gain`` (the error is 1, eq. 16): the joint
    moves away from the limit at ``gain`` rad/s.

    Args:
        joint: ``"q1".."q4"`` or an index 0..3.
        lower, upper: limits, rad; default the robot's ``joint_limits``.
        activation: ``alpha``, distance from a limit where the task switches on, rad (> 0).
        release: ``delta``, distance from the limit where it switches off again, rad.
        gain: speed at which the joint is pushed away, rad/s.
    """

    dim = 1
    set_based = True

    def __init__(
        self,
        joint: int | str,
        lower: float | None = None,
        upper: float | None = None,
        activation: float = 0.05,
        release: float = 0.10,
        gain: float = 1.0,
        name: str | None = None,
    ) -> None:
        super().__init__(gain, None, name or f"JointLimit[{joint}]")
        self.joint = joint
        self.lower = None if lower is None else check_scalar(f"{self.name}: lower limit", lower)
        self.upper = None if upper is None else check_scalar(f"{self.name}: upper limit", upper)
        self.alpha = check_scalar(f"{self.name}: activation threshold", activation)
        self.delta = check_scalar(f"{self.name}: release threshold", release)
        if self.alpha < 0:
            raise ValueError(f"{self.name}: activation threshold must be >= 0, got {activation}")
        if self.delta <= self.alpha:
            raise ValueError(
                f"{self.name}: release threshold {release} must be larger than the activation "
                f"threshold {activation} (otherwise the task chatters)"
            )
        if self.lower is not None and self.upper is not None:
            self._check_limits(self.lower, self.upper)
        self.activation = 0.0
        self._resolved: tuple[object, tuple[int, int, float, float]] | None = None

    def _check_limits(self, lower: float, upper: float) -> None:
        if lower >= upper:
            raise ValueError(f"{self.name}: lower limit {lower} must be below upper limit {upper}")
        if upper - lower <= 2 * self.delta:
            raise ValueError(
                f"{self.name}: limits [{lower}, {upper}] are closer than twice the release "
                f"threshold {self.delta}"
            )

    def _resolve(self, configuration: Configuration) -> tuple[int, int, float, float]:
        """Index in ``q``, column in ``zeta`` and limits for this robot (cached per robot)."""
        robot = configuration.robot
        cached = self._resolved
        if cached is not None and cached[0] is robot:
            return cached[1]
        j = robot.joint_index(self.joint)
        lower = float(robot.joint_limits.lower[j]) if self.lower is None else self.lower
        upper = float(robot.joint_limits.upper[j]) if self.upper is None else self.upper
        self._check_limits(lower, upper)
        out = (robot.arm_q_index[j], robot.arm_v_index[j], lower, upper)
        self._resolved = (robot, out)
        return out

    def limits(self, configuration: Configuration) -> tuple[float, float]:
        """``(lower, upper)`` used for this robot, rad."""
        return self._resolve(configuration)[2:]

    def joint_value(self, configuration: Configuration) -> float:
        """Current angle of the joint, rad."""
        return float(configuration.q[self._resolve(configuration)[0]])

    def compute_activation(self, configuration: Configuration) -> float:
        iq, _, lower, upper = self._resolve(configuration)
        q = configuration.q_list[iq]
        a = self.activation
        if a == 0.0:
            if q >= upper - self.alpha:
                a = -1.0
            elif q <= lower + self.alpha:
                a = 1.0
        elif (a < 0.0 and q <= upper - self.delta) or (a > 0.0 and q >= lower + self.delta):
            a = 0.0
        if a != self.activation:
            self.activation = a
        return a

    def compute_error(self, configuration: Configuration) -> np.ndarray:
        return _ONE

    def compute_jacobian(self, configuration: Configuration) -> np.ndarray:
        J = np.zeros((1, configuration.robot.nv))
        J[0, self._resolve(configuration)[1]] = 1.0
        return J

    def reset(self) -> None:
        self.activation = 0.0
