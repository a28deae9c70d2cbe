"""Task parameters go through the one validation path; errors of extreme inputs stay finite."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taskprio import Configuration
from taskprio.tasks import (
    BaseOrientationTask,
    ConfigurationTask,
    JointLimitTask,
    JointPositionTask,
    ObstacleTask,
    OrientationTask,
    PositionTask,
)

BAD_VECTORS = [None, "abc", ["1", "2", "3"], np.zeros((1, 3)), np.zeros(2), np.zeros(17),
               [0.0, math.nan, 0.0], [math.inf, 0, 0]]
BAD_SCALARS = [None, "0.5", True, math.nan, -math.inf, np.zeros(2), [1.0]]


@pytest.mark.parametrize("value", BAD_VECTORS)
def test_bad_vector_parameters_raise_naming_task_and_quantity(value):
    with pytest.raises(ValueError, match=r"^reach: target "):
        PositionTask(value, name="reach")
    if value is not None:  # None: no feed-forward
        with pytest.raises(ValueError, match=r"^reach: feedforward "):
            PositionTask([0, 0, 0], feedforward=value, name="reach")
    with pytest.raises(ValueError, match=r"^obs: centre "):
        ObstacleTask(value, 0.3, 0.4, name="obs")
    task = PositionTask([0, 0, 0], name="reach")
    with pytest.raises(ValueError, match=r"^reach: target "):
        task.target = value
    assert task.target.tolist() == [0.0, 0.0, 0.0]  # unchanged after a rejected assignment


@pytest.mark.parametrize("value", BAD_SCALARS)
def test_bad_scalar_parameters_raise_naming_task_and_quantity(value):
    with pytest.raises(ValueError, match=r"^yaw: target yaw must be"):
        OrientationTask(value, name="yaw")
    with pytest.raises(ValueError, match=r"^JointLimit\[q1\]: activation threshold"):
        JointLimitTask("q1", activation=value)
    with pytest.raises(ValueError, match=r"^obs: activation radius must be"):
        ObstacleTask([0, 0, 0], value, 0.4, name="obs")


@pytest.mark.parametrize("gain", [math.nan, -1.0, [1, 2], "fast", None, [1, 1, math.inf]])
def test_bad_gains_raise(gain):
    with pytest.raises(ValueError, match=r"^reach: gain"):
        PositionTask([0, 0, 0], gain=gain, name="reach")


def test_targets_are_copied_so_a_caller_cannot_change_them_unchecked():
    target = np.array([1.0, 2.0, 3.0])
    task = PositionTask(target)
    target[0] = math.nan
    assert task.target.tolist() == [1.0, 2.0, 3.0]


def test_errors_of_huge_angles_and_distances_stay_finite(robot):
    q = np.array([1e300, -1e300, 1.7e308, 0.0, -0.5, -0.3, 0.0])
    c = Configuration(robot, q)
    for task in (OrientationTask(-1.7e308), BaseOrientationTask(-1.7e308),
                 ConfigurationTask([0, 0, 0, -1.7e308]), JointPositionTask("q2", 1e300)):
        err = task.compute_error(c)
        assert np.all(np.isfinite(err))
        if not isinstance(task, JointPositionTask):
            assert -math.pi <= err[-1] <= math.pi
    # 2e300 m from an obstacle with a 3e300 m activation radius: the squared distance
    # overflows, the distance does not; the task is active and pushes along +x
    obstacle = ObstacleTask([-1e300, -1e300, 0.0], 3e300, 1e301, point="base")
    assert obstacle.distance(c) == pytest.approx(2e300)
    assert obstacle.compute_activation(c) == 1.0
    J = obstacle.compute_jacobian(c)
    np.testing.assert_allclose(J, [[math.cos(1.7e308), 0, 0, 0, 0, 0]], atol=1e-12)
