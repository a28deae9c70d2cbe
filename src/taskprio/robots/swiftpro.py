"""The uArm Swift Pro alone, in its base frame ``A`` (``q = zeta = [q1..q4]``)."""

from __future__ import annotations

import math

import numpy as np

# The module, not its names: kinematics.swiftpro imports robots.params, so this module can
# be loaded while kinematics.swiftpro is still half initialised (no import cycle then).
import taskprio.kinematics.swiftpro as arm_kinematics
from taskprio.robots.model import JointLimits, RobotModel
from taskprio.robots.params import SWIFTPRO, SwiftProParams
from taskprio.validation import short_repr

__all__ = ["SwiftPro"]


class SwiftPro(RobotModel):
    """Kinematics of the arm alone: the controller of tasks E and F (base standing still).

    Positions are in the arm frame ``A`` (z down, at the centre of the arm's base). Points:
    ``"ee"`` (cup tip) and ``"base"`` (origin of ``A``). :meth:`ee_yaw` is ``q1 + q4``;
    :meth:`link_positions` gives the arm base origin, shoulder, elbow, wrist and cup tip
    (5 x 3); :meth:`integrate` is ``q + zeta * dt`` (the arm is velocity-controlled).
    """

    points = ("ee", "base")
    has_base = False

    def __init__(self, params: SwiftProParams = SWIFTPRO) -> None:
        self.params = params
        self.nq = self.nv = 4
        self.config_names = params.joint_names
        self.velocity_names = tuple(f"d{n}" for n in params.joint_names)
        self.arm_q_index = (0, 1, 2, 3)
        self.arm_v_index = (0, 1, 2, 3)
        self.joint_limits = JointLimits(
            np.array(params.lower_limits), np.array(params.upper_limits)
        )
        self.max_velocity = np.array(params.max_joint_velocity)

    def _ee_position(self, q: np.ndarray) -> np.ndarray:
        return arm_kinematics._arm_ee_position(q.tolist(), self.params)

    def _ee_yaw(self, q: np.ndarray) -> float:
        q1, _, _, q4 = q.tolist()
        return q1 + q4

    def _jacobian(self, q: np.ndarray) -> np.ndarray:
        return arm_kinematics._arm_ee_jacobian(q.tolist(), self.params)

    def _link_positions(self, q: np.ndarray) -> np.ndarray:
        return arm_kinematics._arm_link_positions(q.tolist(), self.params)

    def _point_position(self, q: np.ndarray, point: str) -> np.ndarray:
        return self._ee_position(q) if point == "ee" else np.zeros(3)

    def _point_jacobian(self, q: np.ndarray, point: str) -> np.ndarray:
        return self._jacobian(q)[:3] if point == "ee" else np.zeros((3, 4))

    def _integrate(self, q: np.ndarray, zeta: np.ndarray, dt: float) -> np.ndarray:
        out = [a + b * dt for a, b in zip(q.tolist(), zeta.tolist(), strict=True)]
        if not all(map(math.isfinite, out)):
            raise ValueError(
                f"integrating velocity zeta {short_repr(zeta)} for dt={dt!r} s from "
                f"configuration q {short_repr(q)} overflows (values too large to compute with)"
            )
        return np.array(out)
