"""Closed-form kinematics of the uArm Swift Pro in its own base frame ``A`` (z down).

The arm is a parallel mechanism that keeps the suction cup vertical, so its geometry
reduces to the report's eq. (4)-(7): ``E* = l2 cos q3 - l1 sin q2 + c_w + c_s`` is the
horizontal reach, the cup sits at ``(E* cos q1, E* sin q1)`` and its height follows q2, q3.
The cup always points straight down and turns with ``q1 + q4`` about z.

Functions take the arm joints ``q = [q1, q2, q3, q4]`` (rad) and a
:class:`~taskprio.robots.params.SwiftProParams`; positions are in m in frame ``A``. They
check ``q`` (four finite numbers, else ``ValueError``); the robot models call the unchecked
``_``-prefixed forms on a configuration they have checked once.
"""

from __future__ import annotations

import math

import numpy as np

from taskprio.robots.params import SWIFTPRO, SwiftProParams
from taskprio.validation import check_scalar, check_vector

__all__ = ["arm_ee_jacobian", "arm_ee_position", "arm_link_positions", "arm_reach"]


def _arm_q(q: object, p: SwiftProParams) -> list[float]:
    return check_vector("arm joints q", q, 4, p.joint_names).tolist()


def arm_reach(q2: float, q3: float, p: SwiftProParams = SWIFTPRO) -> float:
    """Horizontal distance ``E*`` from the arm's z axis to the cup axis, eq. (4), m."""
    return _arm_reach(check_scalar("q2", q2), check_scalar("q3", q3), p)


def _arm_reach(q2: float, q3: float, p: SwiftProParams) -> float:
    return (
        p.upper_arm * math.cos(q3) - p.lower_arm * math.sin(q2) + p.wrist_offset + p.shoulder_offset
    )


def arm_ee_position(q: np.ndarray, p: SwiftProParams = SWIFTPRO) -> np.ndarray:
    """Tip of the suction cup in frame ``A``, eq. (5)-(7), m."""
    return _arm_ee_position(_arm_q(q, p), p)


def _arm_ee_position(q: list[float], p: SwiftProParams) -> np.ndarray:
    q1, q2, q3 = q[:3]
    r = _arm_reach(q2, q3, p)
    z = p.cup_drop - p.base_height - p.lower_arm * math.cos(q2) - p.upper_arm * math.sin(q3)
    return np.array([r * math.cos(q1), r * math.sin(q1), z])


def arm_link_positions(q: np.ndarray, p: SwiftProParams = SWIFTPRO) -> np.ndarray:
    """Points of the arm in frame ``A``, shape (5, 3), rows: arm base origin, shoulder
    (appendix A, eq. 40-43), elbow (eq. 33-36), wrist (eq. 26-29), cup tip (eq. 4-7).

    Eq. (41)-(42) of the report print ``L_2`` where the shoulder's ``L_1`` is meant.
    """
    return _arm_link_positions(_arm_q(q, p), p)


def _arm_link_positions(q: list[float], p: SwiftProParams) -> np.ndarray:
    q1, q2, q3 = q[:3]
    c1, s1 = math.cos(q1), math.sin(q1)
    radial = [
        0.0,
        p.shoulder_offset,
        p.shoulder_offset - p.lower_arm * math.sin(q2),
        p.shoulder_offset - p.lower_arm * math.sin(q2) + p.upper_arm * math.cos(q3),
    ]
    heights = [
        0.0,
        -p.base_height,
        -p.base_height - p.lower_arm * math.cos(q2),
        -p.base_height - p.lower_arm * math.cos(q2) - p.upper_arm * math.sin(q3),
    ]
    radial.append(radial[3] + p.wrist_offset)
    heights.append(heights[3] + p.cup_drop)
    return np.array([[r * c1, r * s1, z] for r, z in zip(radial, heights, strict=True)])


def arm_ee_jacobian(q: np.ndarray, p: SwiftProParams = SWIFTPRO) -> np.ndarray:
    """Geometric Jacobian of the cup in frame ``A``, 6 x 4, rows ``[vx, vy, vz, wx, wy, wz]``.

    Derived from eq. (5)-(7). The angular rows differ from the report's eq. (9): the parallel
    mechanism keeps the cup vertical, so q2 and q3 do not rotate it (``wx = wy = 0``) and
    only ``q1 + q4`` turns it about z. (Eq. 9's rows ``[0 0 -1 0]`` and ``[0 -1 0 0]`` are
    the rotation rates of the links, not of the cup.)
    """
    return _arm_ee_jacobian(_arm_q(q, p), p)


def _arm_ee_jacobian(q: list[float], p: SwiftProParams) -> np.ndarray:
    q1, q2, q3 = q[:3]
    c1, s1 = math.cos(q1), math.sin(q1)
    r = _arm_reach(q2, q3, p)
    dr2 = -p.lower_arm * math.cos(q2)
    dr3 = -p.upper_arm * math.sin(q3)
    J = np.zeros((6, 4))
    J[0, 0], J[0, 1], J[0, 2] = -r * s1, dr2 * c1, dr3 * c1
    J[1, 0], J[1, 1], J[1, 2] = r * c1, dr2 * s1, dr3 * s1
    J[2, 1] = p.lower_arm * math.sin(q2)
    J[2, 2] = -p.upper_arm * math.cos(q3)
    J[5, 0] = 1.0
    J[5, 3] = 1.0
    return J
