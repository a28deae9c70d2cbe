"""The whole robot: eq. (10)-(13), the DH base columns, Jacobians by finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taskprio.kinematics.unicycle import body_velocity, integrate_unicycle, wheel_speeds
from taskprio.robots import TURTLEBOT
from tests.helpers import fd_zeta, random_q


def report_eq_10_to_12(q):
    x, y, th, q1, q2, q3, _ = q
    e_star = (158.8 * math.cos(q3) - 142 * math.sin(q2) + 56.5 + 13.2) / 1000
    return np.array([
        e_star * math.sin(q1 + th) + 0.0507 * math.cos(th) + x,
        -e_star * math.cos(q1 + th) + 0.0507 * math.sin(th) + y,
        (72.2 - 108 - 142 * math.cos(q2) - 158.8 * math.sin(q3) - 198) / 1000,
    ])


def eq_13(q):
    """W_T_E = W_T_R R_T_A A_T_E, the report's eq. (13) written as matrices."""
    x, y, th = q[:3]
    c, s = math.cos(th), math.sin(th)
    W_T_R = np.array([[c, -s, 0, x], [s, c, 0, y], [0, 0, 1, 0], [0, 0, 0, 1]])
    cm, sm = math.cos(-math.pi / 2), math.sin(-math.pi / 2)
    R_T_A = np.array([[cm, -sm, 0, 0.0507], [sm, cm, 0, 0], [0, 0, 1, -0.198], [0, 0, 0, 1]])
    from taskprio.kinematics import arm_ee_position

    A_T_E = np.eye(4)
    A_T_E[:3, 3] = arm_ee_position(q[3:])
    return W_T_R @ R_T_A @ A_T_E, W_T_R @ R_T_A


def test_forward_kinematics_equals_report_at_random_configurations(robot, rng):
    for q in random_q(rng, 3000):
        np.testing.assert_allclose(robot.ee_position(q), report_eq_10_to_12(q), atol=1e-12)
        assert robot.ee_yaw(q) == pytest.approx(q[2] - math.pi / 2 + q[3] + q[6])


def test_dh_arm_frame_is_eq_13(robot, rng):
    for q in random_q(rng, 200):
        T_E, T_A = eq_13(q)
        np.testing.assert_allclose(robot.arm_frame(q), T_A, atol=1e-12)
        np.testing.assert_allclose(robot.ee_position(q), T_E[:3, 3], atol=1e-12)


def test_jacobian_equals_finite_differences(robot, rng):
    def pos_yaw(q):
        return np.r_[robot.ee_position(q), robot.ee_yaw(q)]

    for q in random_q(rng, 300):
        J = robot.jacobian(q)
        assert J.shape == (6, 6)
        np.testing.assert_allclose(J[[0, 1, 2, 5]], fd_zeta(robot, pos_yaw, q), atol=1e-7)
        np.testing.assert_allclose(J[3:5], 0.0, atol=1e-15)


def test_base_columns_come_from_algorithm_1(robot, rng):
    """The v, w columns equal the general DH Jacobian of Table 2 evaluated at the cup."""
    for q in random_q(rng, 100):
        base = np.eye(4)
        base[:2, 3] = q[:2]
        J_dh = robot.base_chain.jacobian([q[2], 0.0], base=base, point=robot.ee_position(q))
        J = robot.jacobian(q)
        np.testing.assert_allclose(J[:, 0], J_dh[:, 1], atol=1e-12)  # prismatic = v
        np.testing.assert_allclose(J[:, 1], J_dh[:, 0], atol=1e-12)  # revolute = w
        # and the v column is the heading, as the unicycle says
        np.testing.assert_allclose(J[:3, 0], [math.cos(q[2]), math.sin(q[2]), 0], atol=1e-12)


@pytest.mark.parametrize("point", ["ee", "base", "arm_base"])
def test_point_jacobians_equal_finite_differences(robot, rng, point):
    for q in random_q(rng, 50):
        J = robot.point_jacobian(q, point)
        fd = fd_zeta(robot, lambda qq: robot.point_position(qq, point), q)
        np.testing.assert_allclose(J, fd, atol=1e-7)


def test_base_point_jacobian_shortcut_equals_algorithm_1(robot, rng):
    for q in random_q(rng, 50):
        base = np.eye(4)
        base[:2, 3] = q[:2]
        J_dh = robot.base_chain.jacobian([q[2], 0.0], base=base, point=[q[0], q[1], 0.0])
        J = robot.point_jacobian(q, "base")
        np.testing.assert_allclose(J[:, 0], J_dh[:3, 1], atol=1e-12)
        np.testing.assert_allclose(J[:, 1], J_dh[:3, 0], atol=1e-12)
        np.testing.assert_allclose(J[:, 2:], 0.0)


def test_link_positions_end_at_the_cup(robot, rng):
    q = random_q(rng)
    pts = robot.link_positions(q)
    assert pts.shape == (6, 3)
    np.testing.assert_allclose(pts[0], [q[0], q[1], 0.0])
    np.testing.assert_allclose(pts[1], robot.point_position(q, "arm_base"))
    np.testing.assert_allclose(pts[-1], robot.ee_position(q), atol=1e-12)


def test_integrate_exact_arc_matches_many_euler_steps(robot):
    q = np.array([0.5, -0.2, 0.3, 0.1, -0.2, -0.1, 0.0])
    zeta = np.array([0.4, 0.9, 0.1, -0.1, 0.05, 0.2])
    exact = robot.integrate(q, zeta, 1.0)
    fine = q.copy()
    for _ in range(20000):
        fine = robot.integrate(fine, zeta, 1.0 / 20000, method="euler")
    np.testing.assert_allclose(exact, fine, atol=1e-4)
    # one Euler step is eq. (25) literally
    euler = robot.integrate(q, zeta, 0.1, method="euler")
    np.testing.assert_allclose(euler[:3], [0.5 + 0.04 * math.cos(0.3), -0.2 + 0.04 * math.sin(0.3),
                                           0.3 + 0.09])


def test_straight_line_and_turn_in_place():
    np.testing.assert_allclose(integrate_unicycle([0, 0, 0], 1.0, 0.0, 2.0, "exact"), [2, 0, 0])
    np.testing.assert_allclose(integrate_unicycle([1, 1, 0], 0.0, math.pi / 2, 1.0, "exact"),
                               [1, 1, math.pi / 2])
    with pytest.raises(ValueError, match="method"):
        integrate_unicycle([0, 0, 0], 1.0, 0.0, 1.0, "rk4")


def test_wheel_speed_conversion_round_trip_and_ned_turn_direction():
    r, b = TURTLEBOT.wheel_radius, TURTLEBOT.wheel_separation
    wl, wr = wheel_speeds(0.2, 0.5, r, b)
    assert body_velocity(wl, wr, r, b) == pytest.approx((0.2, 0.5))
    # NED: positive yaw rate turns right (north -> east): the left wheel runs faster.
    assert wl > wr
    assert wheel_speeds(0.35, 0.0, r, b) == pytest.approx((10.0, 10.0))


def test_bad_configurations_raise(robot):
    with pytest.raises(ValueError, match=r"shape \(7,\)"):
        robot.check_configuration(np.zeros(6))
    with pytest.raises(ValueError, match="non-finite entries \\['theta'\\]"):
        robot.check_configuration([0, 0, np.nan, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="unknown point"):
        robot.point_position(np.zeros(7), "elbow")
    with pytest.raises(ValueError, match="unknown joint"):
        robot.joint_index("q7")
