"""The task-priority solver: priorities, set-based tasks in closed loop, scaling, weighting."""

from __future__ import annotations

import numpy as np
import pytest

from taskprio import TaskPriority
from taskprio.priority import scale_velocity, textbook_step
from taskprio.tasks import (
    BaseOrientationTask,
    ConfigurationTask,
    JointLimitTask,
    JointPositionTask,
    ObstacleTask,
    OrientationTask,
    PositionTask,
)
from tests.helpers import random_arm, random_q

JOINTS = ("q1", "q2", "q3", "q4")
FREE = 1e6  # max_velocity that never scales


def limits():
    return [JointLimitTask(j) for j in JOINTS]


def random_lower_tasks(rng, robot):
    """Lower-priority tasks asking for arbitrary, conflicting things."""
    tasks = [
        JointPositionTask("q2", rng.uniform(-1, 0), gain=rng.uniform(0.5, 5)),
        OrientationTask(rng.uniform(-3, 3), gain=rng.uniform(0.5, 5)),
        JointPositionTask("q4", rng.uniform(-1, 1), gain=rng.uniform(0.5, 5), name="q4 again"),
    ]
    if robot.has_base:
        tasks.append(BaseOrientationTask(rng.uniform(-3, 3), gain=rng.uniform(0.5, 5)))
    return tasks


@pytest.mark.parametrize("which", ["whole", "arm"])
def test_feasible_top_task_is_achieved_exactly_whatever_lower_tasks_ask(which, robot, arm, rng):
    model = robot if which == "whole" else arm
    for _ in range(100):
        q = random_q(rng, margin=0.2) if which == "whole" else random_arm(rng, margin=0.2)
        top = PositionTask(model.ee_position(q) + rng.uniform(-0.05, 0.05, 3), gain=1.0)
        c = TaskPriority(model, [top, *random_lower_tasks(rng, model)], max_velocity=FREE)
        zeta = c.step(q)
        J = model.jacobian(q)[:3]
        if np.linalg.svd(J, compute_uv=False)[-1] < 0.1:
            continue  # inside the damping region: damped by design
        np.testing.assert_allclose(J @ zeta, top.gain * c.last.errors[0], atol=1e-9)


@pytest.mark.parametrize("weighted", [False, True])
def test_lower_tasks_never_disturb_higher_ones(weighted, robot, rng):
    for _ in range(100):
        q = random_q(rng)
        high = [BaseOrientationTask(rng.uniform(-3, 3)), JointPositionTask("q3", -0.3)]
        weights = rng.uniform(0.1, 10, 6) if weighted else None
        alone = TaskPriority(robot, high, max_velocity=FREE, weights=weights).step(q)
        mid = PositionTask(robot.ee_position(q) + rng.uniform(-0.3, 0.3, 3), gain=2.0)
        full = TaskPriority(robot, [*high, mid, *random_lower_tasks(rng, robot)[:1]],
                            max_velocity=FREE, weights=weights).step(q)
        for task in high:
            from taskprio import Configuration

            J = task.compute_jacobian(Configuration(robot, q))
            np.testing.assert_allclose(J @ full, J @ alone, atol=1e-9)


def test_three_levels_each_protected_from_the_ones_below(robot, rng):
    from taskprio import Configuration

    for _ in range(50):
        q = random_q(rng, margin=0.2)
        t1 = JointPositionTask("q1", 0.5)
        t2 = PositionTask(robot.ee_position(q) + np.array([0.1, -0.1, 0.05]))
        t3 = OrientationTask(1.0)
        z2 = TaskPriority(robot, [t1, t2], max_velocity=FREE, damping=0.0).step(q)
        z3 = TaskPriority(robot, [t1, t2, t3], max_velocity=FREE, damping=0.0).step(q)
        c = Configuration(robot, q)
        for t in (t1, t2):
            J = t.compute_jacobian(c)
            np.testing.assert_allclose(J @ z3, J @ z2, atol=1e-9)


def test_matches_textbook_algorithm_2(robot, arm, rng):
    for model, make_q in ((robot, lambda: random_q(rng)), (arm, lambda: random_arm(rng))):
        for weighted in (False, True):
            for _ in range(40):
                q = make_q()
                tasks = [ObstacleTask(model.ee_position(q) + [0.05, 0, 0], 0.1, 0.2, point="ee",
                                      shape="sphere"),
                         ConfigurationTask(np.r_[model.ee_position(q) + 0.1, 0.3]),
                         JointPositionTask("q2", -0.4)]
                w = rng.uniform(0.5, 5, model.nv) if weighted else None
                fast = TaskPriority(model, tasks, damping=0.05, damping_region=None, weights=w)
                z_fast = fast.step(q)
                for t in tasks:
                    t.reset()
                z_ref = textbook_step(model, tasks, q, 0.05, fast.max_velocity, w)
                np.testing.assert_allclose(z_fast, z_ref, atol=1e-9)


def test_velocity_scaling_keeps_limits_and_direction(robot, rng):
    max_v = np.array([0.5, 1.5, 1.0, 1.0, 1.0, 1.0])
    for _ in range(200):
        q = random_q(rng)
        tasks = [PositionTask(rng.uniform(-3, 3, 3), gain=rng.uniform(1, 20)),
                 *random_lower_tasks(rng, robot)]
        unscaled = TaskPriority(robot, tasks, max_velocity=FREE).step(q)
        c = TaskPriority(robot, tasks, max_velocity=max_v)
        zeta = c.step(q)
        assert np.all(np.abs(zeta) <= max_v + 1e-12)
        s = np.max(np.abs(unscaled) / max_v)
        expected = unscaled / s if s > 1 else unscaled
        np.testing.assert_allclose(zeta, expected, atol=1e-12)
        assert c.last.scale == pytest.approx(max(s, 1.0))


def test_scale_velocity_uses_absolute_values():
    zeta, s = scale_velocity(np.array([-3.0, 1.0]), np.array([1.0, 1.0]))
    np.testing.assert_allclose(zeta, [-1.0, 1 / 3])
    assert s == 3.0
    same, s = scale_velocity(np.array([-0.5, 0.2]), np.array([1.0, 1.0]))
    np.testing.assert_allclose(same, [-0.5, 0.2])
    assert s == 1.0


def test_heavily_weighted_base_barely_moves_while_the_arm_reaches(robot):
    q0 = np.array([0.0, 0.0, 0.0, 0.8, -0.6, -0.3, 0.0])
    target = robot.ee_position(q0) + [0.06, 0.04, 0.05]

    def run(weights):
        task = PositionTask(target, gain=1.0)
        c = TaskPriority(robot, [*limits(), task], weights=weights)
        q = q0.copy()
        for _ in range(1500):
            q = robot.integrate(q, c.step(q), 0.01)
        return q, np.linalg.norm(task.compute_error(__import__("taskprio").Configuration(robot, q)))

    q_w, err_w = run(np.array([1000.0, 1000.0, 1, 1, 1, 1]))
    q_n, err_n = run(None)
    assert err_w < 0.005 and err_n < 0.005
    base_w = np.linalg.norm(q_w[:2] - q0[:2]) + abs(q_w[2] - q0[2])
    base_n = np.linalg.norm(q_n[:2] - q0[:2]) + abs(q_n[2] - q0[2])
    assert base_w < 0.005
    assert base_n > 5 * base_w


def test_weights_can_change_at_run_time(robot):
    c = TaskPriority(robot, [PositionTask([1, 1, -0.3])])
    q = np.array([0.0, 0.0, 0.0, 0.8, -0.6, -0.3, 0.0])
    z0 = c.step(q)
    c.weights = [100, 100, 1, 1, 1, 1]
    z1 = c.step(q)
    assert abs(z1[0]) < abs(z0[0])
    c.weights = None
    np.testing.assert_allclose(c.step(q), z0)


@pytest.mark.parametrize("which", ["whole", "arm"])
def test_closed_loop_reaches_reachable_targets_and_respects_joint_limits(which, robot, arm, rng):
    model = robot if which == "whole" else arm
    lo, hi = model.joint_limits
    idx = list(model.arm_q_index)
    worst = 0.0
    for trial in range(12):
        if which == "whole":
            q = random_q(rng) * [0.2, 0.2, 1, 1, 1, 1, 1]
            goal_q = random_q(rng, margin=0.15) * [0.3, 0.3, 1, 1, 1, 1, 1]
        else:
            q = random_arm(rng)
            goal_q = random_arm(rng, margin=0.15)
        task = PositionTask(model.ee_position(goal_q), gain=1.0)
        c = TaskPriority(model, [*limits(), task])
        dt = 0.01
        for _ in range(3000):
            q = model.integrate(q, c.step(q), dt)
            worst = max(worst, float(np.max(lo - q[idx])), float(np.max(q[idx] - hi)))
            if np.linalg.norm(c.last.errors[-1]) < 0.005:
                break
        err = np.linalg.norm(model.ee_position(q) - task.target)
        assert err < 0.01, f"trial {trial}: error {err:.4f} m from start {q}"
    assert worst <= 1e-3, f"a joint left its limits by {worst} rad"


def test_set_based_tasks_hold_joints_inside_limits_under_a_pulling_task(robot, rng):
    """A lower task drags every joint beyond its limit; the limits win."""
    lo, hi = robot.joint_limits
    for _ in range(5):
        q = random_q(rng, margin=0.1) * [0.1, 0.1, 1, 1, 1, 1, 1]
        goals = [2.5, 1.0, -2.5, 2.5]
        pulls = [JointPositionTask(j, t, gain=3.0) for j, t in zip(JOINTS, goals, strict=True)]
        c = TaskPriority(robot, [*limits(), *pulls])
        for _ in range(600):
            q = robot.integrate(q, c.step(q), 0.01)
            assert np.all(q[3:] >= lo - 1e-3) and np.all(q[3:] <= hi + 1e-3)


def test_obstacle_keeps_base_out_while_ee_task_pulls_it_in(robot):
    centre = np.array([1.0, 0.0, 0.0])
    obstacle = ObstacleTask(centre, 0.4, 0.5, point="base")
    task = PositionTask([1.0, 0.0, -0.1], gain=1.0)
    c = TaskPriority(robot, [obstacle, *limits(), task])
    q = np.array([-0.5, 0.1, 0.0, 1.2, -0.5, -0.3, 0.0])
    min_d = np.inf
    for _ in range(3000):
        q = robot.integrate(q, c.step(q), 0.01)
        min_d = min(min_d, float(np.hypot(q[0] - 1, q[1])))
    assert min_d > 0.4 - 0.01


def test_step_records_errors_and_activations(robot):
    tasks = [*limits(), PositionTask([1, 0, -0.3])]
    c = TaskPriority(robot, tasks)
    c.step(np.zeros(7))
    assert c.last.names == ("JointLimit[q1]", "JointLimit[q2]", "JointLimit[q3]",
                            "JointLimit[q4]", "PositionTask")
    assert c.last.activations[-1] == 1.0
    np.testing.assert_allclose(c.last.error_of("PositionTask"), tasks[-1].compute_error(
        __import__("taskprio").Configuration(robot, np.zeros(7))))
    with pytest.raises(KeyError, match="no task"):
        c.last.error_of("nope")


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"damping": -0.1}, "damping"),
        ({"damping": np.nan}, "damping"),
        ({"max_velocity": 0.0}, "max_velocity"),
        ({"max_velocity": [1, 1, 1]}, "max_velocity"),
        ({"weights": [1, 1, 1, 1, 1, -1]}, "weights"),
        ({"weights": [1, 1, 1, 1, 1, np.nan]}, "weights"),
        ({"damping_region": 0.0}, "damping_region"),
        ({"tasks": ["not a task"]}, "Task instances"),
        ({"tasks": [PositionTask([0, 0, 0]), PositionTask([1, 0, 0])]}, "unique"),
    ],
)
def test_bad_solver_parameters_raise(robot, kwargs, message):
    args = {"tasks": [PositionTask([0, 0, 0])], **kwargs}
    with pytest.raises(ValueError, match=message):
        TaskPriority(robot, **args)


def test_bad_configuration_raises_naming_the_problem(robot):
    c = TaskPriority(robot, [PositionTask([0, 0, 0])])
    with pytest.raises(ValueError, match=r"shape \(7,\)"):
        c.step(np.zeros(6))
    with pytest.raises(ValueError, match="non-finite entries \\['q2'\\]"):
        c.step([0, 0, 0, 0, np.nan, 0, 0])
    with pytest.raises(ValueError, match="non-finite"):
        c.step(np.array([0, 0, 0, 0, 0, np.inf, 0]))


def test_textbook_kinematics_agree_with_the_fast_ones(robot, rng):
    from taskprio.priority.reference import TextbookConfiguration

    for q in random_q(rng, 50):
        slow = TextbookConfiguration(robot, q)
        np.testing.assert_allclose(slow.jacobian, robot.jacobian(q), atol=1e-12)
        for point in ("base", "arm_base", "ee"):
            np.testing.assert_allclose(slow.point_jacobian(point),
                                       robot.point_jacobian(q, point), atol=1e-12)
