"""ConfigurationTask.yaw_blend: the orientation row gives way far from the target."""

from __future__ import annotations

import numpy as np
import pytest

from taskprio.configuration import Configuration
from taskprio.robots import turtlebot_swiftpro
from taskprio.tasks import ConfigurationTask

ROBOT = turtlebot_swiftpro()
Q = np.array([0.1, -0.2, 0.4, 1.1, -0.6, -0.3, 0.7])


def test_blend_schedule_and_rows():
    ee = ROBOT.ee_position(Q)
    far = ConfigurationTask([*(ee + [1.0, 0, 0]), 0.5], yaw_blend=(0.25, 0.03))
    near = ConfigurationTask([*(ee + [0.02, 0, 0]), 0.5], yaw_blend=(0.25, 0.03))
    conf = Configuration(ROBOT, Q)
    assert far.blend(conf) == 0.0 and near.blend(conf) == 1.0
    # Far away the fourth row centres the wrist: error -q4, Jacobian e_q4.
    assert far.compute_error(conf)[3] == pytest.approx(-Q[6])
    assert far.compute_jacobian(conf)[3] == pytest.approx([0, 0, 0, 0, 0, 1])
    # Close in it is the plain yaw row.
    plain = ConfigurationTask([*(ee + [0.02, 0, 0]), 0.5])
    assert near.compute_error(conf) == pytest.approx(plain.compute_error(conf))
    assert near.compute_jacobian(conf) == pytest.approx(plain.compute_jacobian(conf))


def test_blended_row_jacobian_matches_finite_differences():
    ee = ROBOT.ee_position(Q)
    task = ConfigurationTask([*(ee + [0.1, 0.05, 0]), 0.5], yaw_blend=(0.25, 0.03))
    conf = Configuration(ROBOT, Q)
    a = task.blend(conf)
    assert 0.0 < a < 1.0
    J = task.compute_jacobian(conf)

    def sigma4(q):
        return a * ROBOT.ee_yaw(q) + (1 - a) * q[6]

    h = 1e-6
    for k in range(6):
        zeta = np.zeros(6)
        zeta[k] = 1.0
        qp, qm = ROBOT.integrate(Q, zeta, h), ROBOT.integrate(Q, -zeta, h)
        fd = (sigma4(qp) - sigma4(qm)) / (2 * h)
        assert J[3, k] == pytest.approx(fd, abs=1e-5)
        fd_p = (ROBOT.ee_position(qp) - ROBOT.ee_position(qm)) / (2 * h)
        assert J[:3, k] == pytest.approx(fd_p, abs=1e-5)


@pytest.mark.parametrize("blend", [(0.1, 0.2), (0.1, -0.01), (float("nan"), 0.0)])
def test_bad_blend_raises(blend):
    with pytest.raises(ValueError, match="yaw_blend"):
        ConfigurationTask([1, 0, -0.2, 0], yaw_blend=blend)
