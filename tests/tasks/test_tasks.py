"""Every task: error, Jacobian (finite differences of its task variable), activation, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taskprio import Configuration
from taskprio.kinematics import wrap_angle
from taskprio.tasks import (
    BaseOrientationTask,
    ConfigurationTask,
    JointLimitTask,
    JointPositionTask,
    ObstacleTask,
    OrientationTask,
    PositionTask,
)
from tests.helpers import fd_zeta, random_arm, random_q


def conf(robot, q):
    return Configuration(robot, q)


# Each case: task factory, the task variable sigma(robot, q) whose derivative is the Jacobian.
CASES = {
    "position": (lambda: PositionTask([1, 0, -0.2]), lambda r, q: r.ee_position(q)),
    "orientation": (lambda: OrientationTask(0.3), lambda r, q: [r.ee_yaw(q)]),
    "configuration": (lambda: ConfigurationTask([1, 0, -0.2, 0.3]),
                      lambda r, q: np.r_[r.ee_position(q), r.ee_yaw(q)]),
    "joint": (lambda: JointPositionTask("q3", -0.2), lambda r, q: [q[r.arm_q_index[2]]]),
    "joint_limit": (lambda: JointLimitTask("q2"), lambda r, q: [q[r.arm_q_index[1]]]),
    "obstacle_ee": (lambda: ObstacleTask([0.3, 0.1, -0.2], 0.2, 0.3, point="ee", shape="sphere"),
                    lambda r, q: [np.linalg.norm(r.ee_position(q) - [0.3, 0.1, -0.2])]),
}


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("which", ["whole", "arm"])
def test_jacobian_is_derivative_of_task_variable(case, which, robot, arm, rng):
    model = robot if which == "whole" else arm
    make, sigma = CASES[case]
    task = make()
    for _ in range(30):
        q = random_q(rng) if which == "whole" else random_arm(rng)
        J = task.compute_jacobian(conf(model, q))
        assert J.shape == (task.dim, model.nv)
        fd = fd_zeta(model, lambda qq, s=sigma, m=model: np.asarray(s(m, qq), float), q)
        np.testing.assert_allclose(J, fd, atol=1e-7)


def test_base_obstacle_cylinder_and_base_orientation_jacobians(robot, rng):
    obstacle = ObstacleTask([1.0, 2.0, -0.5], 0.3, 0.4, point="base", shape="cylinder")
    heading = BaseOrientationTask(0.5)
    for q in random_q(rng, 30):
        c = conf(robot, q)
        fd = fd_zeta(robot, lambda qq: [math.hypot(qq[0] - 1.0, qq[1] - 2.0)], q)
        np.testing.assert_allclose(obstacle.compute_jacobian(c), fd, atol=1e-7)
        assert obstacle.distance(c) == pytest.approx(math.hypot(q[0] - 1, q[1] - 2))
        fd_heading = fd_zeta(robot, lambda qq: [qq[2]], q)
        np.testing.assert_allclose(heading.compute_jacobian(c), fd_heading, atol=1e-7)


def test_errors_are_target_minus_value_and_wrapped(robot):
    q = np.array([0.2, 0.1, 3.0, 0.1, -0.3, -0.2, 0.2])
    c = conf(robot, q)
    np.testing.assert_allclose(PositionTask([1, 2, -0.3]).compute_error(c),
                               np.array([1, 2, -0.3]) - robot.ee_position(q))
    yaw = robot.ee_yaw(q)
    assert OrientationTask(yaw + 0.1).compute_error(c)[0] == pytest.approx(0.1)
    # across +-pi the error takes the short way round
    assert BaseOrientationTask(-3.0).compute_error(c)[0] == pytest.approx(wrap_angle(-6.0))
    assert abs(BaseOrientationTask(-3.0).compute_error(c)[0]) < math.pi
    e = ConfigurationTask([1, 2, -0.3, yaw - 0.2]).compute_error(c)
    assert e[3] == pytest.approx(-0.2)
    assert JointPositionTask(2, 0.0).compute_error(c)[0] == pytest.approx(0.2)


def test_gain_and_feedforward_make_the_desired_velocity(robot):
    task = PositionTask([0, 0, 0], gain=[1.0, 2.0, 3.0], feedforward=[0.1, 0.0, -0.1])
    np.testing.assert_allclose(task.desired_velocity(np.ones(3)), [1.1, 2.0, 2.9])


def test_joint_limit_activates_and_releases_at_the_thresholds(robot):
    task = JointLimitTask("q2", activation=0.05, release=0.15)  # q2 in [-pi/2, 0.05]
    q = np.zeros(7)

    def step(value):
        q[4] = value
        return task.compute_activation(conf(robot, q))

    upper = 0.05
    assert step(upper - 0.06) == 0.0
    assert step(upper - 0.05) == -1.0  # reaches q_max - alpha: push down
    assert step(upper - 0.10) == -1.0  # between the thresholds: stays on, no chatter
    assert step(upper - 0.06) == -1.0
    assert step(upper - 0.15) == 0.0  # reaches q_max - delta: released
    assert step(upper - 0.10) == 0.0  # between the thresholds again: stays off
    lower = -math.pi / 2
    assert step(lower + 0.06) == 0.0
    assert step(lower + 0.05) == 1.0  # push up
    assert step(lower + 0.12) == 1.0
    assert step(lower + 0.15) == 0.0  # released at q_min + delta (report's eq. 18 says minus)
    task.compute_activation(conf(robot, q))
    step(lower)
    task.reset()
    assert task.activation == 0.0


def test_obstacle_activates_inside_r_alpha_and_releases_outside_r_delta(robot):
    task = ObstacleTask([0.0, 0.0, 0.0], activation_radius=0.3, release_radius=0.45)
    q = np.zeros(7)
    seq = [(0.5, 0.0), (0.31, 0.0), (0.3, 1.0), (0.2, 1.0), (0.4, 1.0), (0.45, 0.0), (0.35, 0.0)]
    for x, expected in seq:
        q[0] = x
        assert task.compute_activation(conf(robot, q)) == expected, x


def test_set_based_error_pushes_away(robot):
    task = JointLimitTask("q1")
    q = np.zeros(7)
    q[3] = math.pi / 2 - 0.01
    c = conf(robot, q)
    a = task.compute_activation(c)
    assert a * task.desired_velocity(task.compute_error(c))[0] < 0  # moves q1 down


@pytest.mark.parametrize(
    ("factory", "message"),
    [
        (lambda: PositionTask([0, 0]), r"PositionTask: target must have shape \(3,\)"),
        (lambda: PositionTask([0, np.nan, 0]), "finite"),
        (lambda: PositionTask([0, 0, 0], gain=-1.0), "gain"),
        (lambda: PositionTask([0, 0, 0], gain=[1, 2]), "gain"),
        (lambda: OrientationTask(np.inf), "finite"),
        (lambda: ConfigurationTask([0, 0, 0]), r"shape \(4,\), got shape \(3,\)"),
        (lambda: JointLimitTask("q1", lower=1.0, upper=-1.0), "lower limit 1.0 must be below"),
        (lambda: JointLimitTask("q1", activation=0.2, release=0.1), "release threshold"),
        (lambda: JointLimitTask("q1", activation=-0.1), "activation threshold"),
        (lambda: ObstacleTask([0, 0, 0], 0.5, 0.4), "release radius"),
        (lambda: ObstacleTask([0, 0, 0], -0.5, 0.4), "activation radius"),
        (lambda: ObstacleTask([0, 0, 0], 0.3, 0.4, shape="cube"), "shape"),
        (lambda: ObstacleTask([0, 0, "a"], 0.3, 0.4), "centre"),
    ],
)
def test_bad_task_parameters_raise_value_error(factory, message):
    with pytest.raises(ValueError, match=message):
        factory()


def test_bad_targets_at_run_time_and_unknown_joints(robot, arm):
    task = PositionTask([0, 0, 0])
    with pytest.raises(ValueError, match="finite"):
        task.target = [0, 0, np.inf]
    with pytest.raises(ValueError, match="unknown joint"):
        JointPositionTask("q9", 0.0).compute_error(conf(robot, np.zeros(7)))
    with pytest.raises(ValueError, match="no mobile base"):
        BaseOrientationTask(0.0).compute_error(conf(arm, np.zeros(4)))
    with pytest.raises(ValueError, match="unknown point"):
        ObstacleTask([0, 0, 0], 0.3, 0.4, point="elbow").distance(conf(robot, np.zeros(7)))
