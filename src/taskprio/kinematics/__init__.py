"""Pure-numpy kinematics: DH chains (Algorithm 1), the Swift Pro closed form, the unicycle."""

from taskprio.kinematics.dh import DHChain, dh_transform
from taskprio.kinematics.swiftpro import (
    arm_ee_jacobian,
    arm_ee_position,
    arm_link_positions,
    arm_reach,
)
from taskprio.kinematics.unicycle import (
    angle_difference,
    body_velocity,
    integrate_unicycle,
    wheel_speeds,
    wrap_angle,
)

__all__ = [
    "DHChain",
    "angle_difference",
    "arm_ee_jacobian",
    "arm_ee_position",
    "arm_link_positions",
    "arm_reach",
    "body_velocity",
    "dh_transform",
    "integrate_unicycle",
    "wheel_speeds",
    "wrap_angle",
]
