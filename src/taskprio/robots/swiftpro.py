"""The uArm Swift Pro alone, in its base frame ``A`` (``q = zeta = [q1..q4]``)."""

from __future__ import annotations

import math

import numpy as np

from taskprio.kinematics.swiftpro import (
    arm_ee_jacobian,
    arm_ee_position,
    arm_link_positions,
)
from taskprio.robots.model import JointLimits, RobotModel
from taskprio.robots.params import SWIFTPRO, SwiftProParams

__all__ = ["SwiftPro"]


class SwiftPro(RobotModel):
    """Kinematics of the arm alone: the controller of tasks E and F (base standing still).

    Positions are in the arm frame ``A`` (z down, at the centre of the arm's base).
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

    def ee_position(self, q: np.ndarray) -> np.ndarray:
        return arm_ee_position(q, self.params)

    def ee_yaw(self, q: np.ndarray) -> float:
        """``q1 + q4``, rad."""
        return float(q[0]) + float(q[3])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        return arm_ee_jacobian(q, self.params)

    def link_positions(self, q: np.ndarray) -> np.ndarray:
        """Arm base origin, shoulder, elbow, wrist, cup tip (5 x 3)."""
        return arm_link_positions(q, self.params)

    def point_position(self, q: np.ndarray, point: str) -> np.ndarray:
        self._check_point(point)
        return self.ee_position(q) if point == "ee" else np.zeros(3)

    def point_jacobian(self, q: np.ndarray, point: str) -> np.ndarray:
        self._check_point(point)
        return self.jacobian(q)[:3] if point == "ee" else np.zeros((3, 4))

    def integrate(self, q: np.ndarray, zeta: np.ndarray, dt: float) -> np.ndarray:
        """``q + zeta * dt`` (the arm is velocity-controlled)."""
        if not math.isfinite(dt) or dt < 0:
            raise ValueError(f"time step dt must be finite and >= 0, got {dt}")
        return np.asarray(q, dtype=float) + np.asarray(zeta, dtype=float) * dt
