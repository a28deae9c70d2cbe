"""The set-based base-clearance task: Jacobian, activation, priority over the cup's target."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taskprio import Configuration, TaskPriority
from taskprio.priority import compiled
from taskprio.robots.params import TURTLEBOT
from taskprio.tasks import BaseClearanceTask, JointLimitTask, PositionTask
from tests.helpers import fd_zeta, random_q

CIRCLES = np.array(TURTLEBOT.footprint_circles)


def wall(x: float, y0: float = -3.0, y1: float = 3.0, step: float = 0.01) -> np.ndarray:
    """Points of a wall along y at ``x`` (a lidar sees it so)."""
    y = np.arange(y0, y1 + 1e-9, step)
    return np.column_stack([np.full_like(y, x), y])


def footprint_clearance(q: np.ndarray, points: np.ndarray) -> float:
    """Exact least distance of the footprint's discs to the points (independent of the task)."""
    x, y, th = q[:3]
    c, s = math.cos(th), math.sin(th)
    best = math.inf
    for cx, cy, r in CIRCLES:
        centre = np.array([x + c * cx - s * cy, y + s * cx + c * cy])
        best = min(best, float(np.min(np.linalg.norm(points - centre, axis=1))) - r)
    return best


def test_jacobian_rows_are_derivatives_of_the_disc_clearances(robot, rng):
    task = BaseClearanceTask(CIRCLES, release=100.0, min_jacobian=0.0)
    for q in random_q(rng, 30):
        # A cloud of points around the base, none at a tie for the nearest.
        task.points = q[:2] + rng.uniform(-1.5, 1.5, size=(40, 2))
        conf = Configuration(robot, q)
        assert task.compute_activation(conf) == 1.0
        J = task.compute_jacobian(conf)
        assert J.shape == (3, robot.nv)
        fd = fd_zeta(robot, lambda qq: task.clearances(Configuration(robot, qq)), q)
        np.testing.assert_allclose(J, fd, atol=1e-6)
        np.testing.assert_allclose(task.clearances(conf).min(),
                                   footprint_clearance(q, task.points), atol=1e-12)
        # The push: gain * |J_k| along each row, the arm columns untouched.
        np.testing.assert_allclose(task.compute_error(conf), np.linalg.norm(J, axis=1))
        assert not np.any(J[:, 2:])


def test_activates_near_the_boundary_and_releases_with_hysteresis(robot):
    task = BaseClearanceTask(CIRCLES, minimum_distance=0.03, activation=0.015, release=0.03,
                             points=wall(1.0))
    q = np.zeros(7)  # facing the wall: the body disc is the nearest
    seq = [(0.5, 0.0), (0.77, 0.0), (0.79, 1.0), (0.80, 1.0), (0.775, 1.0), (0.763, 0.0),
           (0.775, 0.0)]
    for x, expected in seq:
        q[0] = x
        conf = Configuration(robot, q)
        assert task.compute_activation(conf) == expected, x
        assert task.distance(conf) == pytest.approx(1.0 - x - TURTLEBOT.body_radius)
    q[0] = 0.80
    conf = Configuration(robot, q)
    task.compute_activation(conf)
    J = task.compute_jacobian(conf)
    # Only the body disc is near; pushing it away is driving backwards.
    assert J[0, 0] == pytest.approx(-1.0) and not np.any(J[1:])
    task.reset()
    assert task.activation == 0.0


def test_without_points_the_task_stays_off(robot):
    task = BaseClearanceTask(CIRCLES)
    conf = Configuration(robot, np.zeros(7))
    assert task.distance(conf) == math.inf
    assert task.compute_activation(conf) == 0.0
    assert not np.any(task.compute_jacobian(conf))


def run(robot, tasks, q, steps=600, dt=0.02, clearance=None):
    controller = TaskPriority(robot, tasks, damping=0.05)
    lowest = math.inf
    for _ in range(steps):
        if clearance is not None:
            lowest = min(lowest, footprint_clearance(q, clearance))
        q = robot.integrate(q, controller.step(q), dt)
    if clearance is not None:
        lowest = min(lowest, footprint_clearance(q, clearance))
    return q, lowest, controller


@pytest.mark.parametrize("heading", [0.0, 0.4, -0.7, math.pi])
def test_cup_target_behind_a_wall_yields_and_the_base_keeps_its_clearance(robot, heading):
    points = wall(1.0)
    target = np.array([1.4, 0.3, -0.2])  # behind the wall
    q0 = np.array([0.2, 0.0, heading, 0.0, -0.3, -0.3, 0.0])
    ee = PositionTask(target, gain=1.0)
    limits = [JointLimitTask(j) for j in ("q1", "q2", "q3", "q4")]
    clearance = BaseClearanceTask(CIRCLES, minimum_distance=0.03, points=points)
    q, lowest, controller = run(robot, [clearance, *limits, ee], q0, clearance=points)
    assert lowest >= 0.03  # never closer than the minimum
    assert footprint_clearance(q, points) < 0.03 + 0.04  # about as close as the task allows
    # The cup's task yields: it cannot reach through the wall.
    assert np.linalg.norm(robot.ee_position(q) - target) > 0.1
    assert controller.active_backend == "python"
    # Without the clearance task the same target drives the base into the wall.
    _, no_task, _ = run(robot, [*limits, PositionTask(target, gain=1.0)], q0, clearance=points)
    assert no_task < 0.0


def test_the_base_still_drives_along_a_wall_inside_the_band(robot):
    points = np.column_stack([np.arange(-1.0, 4.0, 0.01), np.full(500, 0.23)])  # wall at y
    q0 = np.array([0.0, 0.0, 0.0, 0.0, -0.3, -0.3, 0.0])
    assert 0.03 < footprint_clearance(q0, points) < 0.06  # inside the band: the task is on
    clearance = BaseClearanceTask(CIRCLES, minimum_distance=0.03, points=points)
    target = np.array([2.0, 0.0, -0.2])
    q, lowest, _ = run(robot, [clearance, PositionTask(target)], q0, steps=800,
                       clearance=points)
    assert lowest >= 0.03
    assert np.linalg.norm(robot.ee_position(q) - target) < 0.02


def test_auto_backend_runs_the_reference_solver_and_compiled_refuses(robot):
    points = wall(1.0)
    q = np.array([0.75, 0.0, 0.1, 0.0, -0.3, -0.3, 0.0])
    make = lambda: [BaseClearanceTask(CIRCLES, points=points),  # noqa: E731
                    PositionTask([1.4, 0.2, -0.2])]
    auto = TaskPriority(robot, make())
    python = TaskPriority(robot, make(), backend="python")
    for _ in range(20):
        z_auto, z_python = auto.step(q), python.step(q)
        np.testing.assert_array_equal(z_auto, z_python)
        q = robot.integrate(q, z_auto, 0.02)
    assert auto.active_backend == "python"
    assert auto.last.activations[0] == 1.0
    if compiled.available():
        with pytest.raises(ValueError, match="base_clearance"):
            TaskPriority(robot, make(), backend="compiled")


@pytest.mark.parametrize("kwargs, message", [
    ({"circles": [[0, 0]]}, "m x 3"),
    ({"circles": [[0, 0, -0.1]]}, "radii"),
    ({"minimum_distance": -0.01}, "minimum distance"),
    ({"activation": 0.03, "release": 0.02}, "release margin"),
    ({"gain": math.nan}, "gain"),
    ({"points": [[0.0, math.nan]]}, "points must be finite"),
    ({"points": [1.0, 2.0, 3.0]}, "n x 2"),
])
def test_bad_parameters_raise_value_error(kwargs, message):
    args = {"circles": CIRCLES, **kwargs}
    with pytest.raises(ValueError, match=message):
        BaseClearanceTask(**args)


def test_an_arm_alone_is_refused(arm):
    task = BaseClearanceTask(CIRCLES, points=wall(1.0))
    with pytest.raises(ValueError, match="mobile base"):
        task.compute_activation(Configuration(arm, np.zeros(4)))
