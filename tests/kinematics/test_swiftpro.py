"""The arm alone: closed form against the report's equations, Jacobian by finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taskprio.kinematics import arm_ee_jacobian, arm_ee_position, arm_link_positions
from tests.helpers import fd_zeta, random_arm


def report_eq_4_to_7(q):
    """Eq. (4)-(7) of the report, in millimetres, converted to metres."""
    q1, q2, q3, _ = q
    e_star = 158.8 * math.cos(q3) - 142 * math.sin(q2) + 56.5 + 13.2
    return np.array([e_star * math.cos(q1), e_star * math.sin(q1),
                     72.2 - 108 - 142 * math.cos(q2) - 158.8 * math.sin(q3)]) / 1000


def test_reference_check_value():
    # shared/REFERENCE.md: with q = 0 the cup is at x = 0.1588 + 0.0132 + 0.0565,
    # z = 0.0722 - 0.108 - 0.142
    np.testing.assert_allclose(arm_ee_position(np.zeros(4)),
                               [0.1588 + 0.0132 + 0.0565, 0, 0.0722 - 0.108 - 0.142], atol=1e-12)


def test_forward_kinematics_equals_report_at_random_configurations(arm, rng):
    for q in random_arm(rng, 3000):
        np.testing.assert_allclose(arm.ee_position(q), report_eq_4_to_7(q), atol=1e-12)
        assert arm.ee_yaw(q) == pytest.approx(q[0] + q[3])


def test_jacobian_equals_finite_differences(arm, rng):
    def pos_yaw(q):
        return np.r_[arm.ee_position(q), arm.ee_yaw(q)]

    for q in random_arm(rng, 300):
        J = arm.jacobian(q)
        assert J.shape == (6, 4)
        np.testing.assert_allclose(J[[0, 1, 2, 5]], fd_zeta(arm, pos_yaw, q), atol=1e-8)
        # The parallel mechanism keeps the cup vertical: no roll or pitch rate.
        np.testing.assert_allclose(J[3:5], 0.0)


def test_link_positions_follow_appendix_a(rng):
    for q in random_arm(rng, 200):
        q1, q2, q3, _ = q
        pts = arm_link_positions(q) * 1000
        l1, l2 = 13.2, -142 * math.sin(q2) + 13.2
        l3 = 158.8 * math.cos(q3) - 142 * math.sin(q2) + 13.2
        np.testing.assert_allclose(pts[0], 0.0, atol=1e-9)
        np.testing.assert_allclose(pts[1], [l1 * math.cos(q1), l1 * math.sin(q1), -108], atol=1e-9)
        np.testing.assert_allclose(
            pts[2], [l2 * math.cos(q1), l2 * math.sin(q1), -108 - 142 * math.cos(q2)], atol=1e-9)
        np.testing.assert_allclose(
            pts[3], [l3 * math.cos(q1), l3 * math.sin(q1),
                     -108 - 142 * math.cos(q2) - 158.8 * math.sin(q3)], atol=1e-9)
        np.testing.assert_allclose(pts[4], arm_ee_position(q) * 1000, atol=1e-9)


def test_arm_jacobian_function_matches_model(arm, rng):
    q = random_arm(rng)
    np.testing.assert_array_equal(arm_ee_jacobian(q), arm.jacobian(q))


def test_pose_is_vertical_cup_with_yaw(arm):
    q = np.array([0.4, -0.3, -0.2, 0.3])
    T = arm.ee_pose(q)
    np.testing.assert_allclose(T[:3, 2], [0, 0, 1])
    assert math.atan2(T[1, 0], T[0, 0]) == pytest.approx(0.7)
    np.testing.assert_allclose(T[:3, 3], arm.ee_position(q))


def test_arm_limits_and_integration(arm):
    lo, hi = arm.joint_limits
    np.testing.assert_allclose(lo, [-math.pi / 2] * 4)
    np.testing.assert_allclose(hi, [math.pi / 2, 0.05, 0.05, math.pi / 2])
    np.testing.assert_allclose(arm.integrate(np.zeros(4), np.ones(4), 0.5), 0.5 * np.ones(4))
    with pytest.raises(ValueError, match="dt"):
        arm.integrate(np.zeros(4), np.ones(4), -1.0)
