"""The state log's poses: the float shortcut of a logged step gives the values of the robot
model's 4 x 4 matrices, bit for bit."""

from __future__ import annotations

import numpy as np

from taskprio.logging.step import transform_values
from taskprio.missions.reporting import _yaw_transform
from taskprio.robots import TurtlebotSwiftPro


def test_logged_transforms_are_those_of_base_pose_and_ee_pose() -> None:
    whole = TurtlebotSwiftPro()
    rng = np.random.default_rng(11)
    for _ in range(2000):
        q = np.concatenate([rng.uniform(-5, 5, 2), rng.uniform(-4, 4, 1),
                            rng.uniform(-1.6, 1.6, 4)])
        x, y, th = q[:3].tolist()
        assert _yaw_transform(x, y, 0.0, th) == transform_values(whole.base_pose(q).tolist())
        ee = whole._ee_position(q).tolist()
        assert (_yaw_transform(*ee, float(whole.ee_yaw(q)))
                == transform_values(whole.ee_pose(q).tolist()))
