"""The SLAM estimator's map: areas cleared of what the robot took away."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taskprio.missions.slam_estimator import SlamEstimator
from taskprio.sim.kinematic import KinematicSim
from taskprio.sim.world import Box, Wall, World

BOX_XY = np.array([1.6, 0.2])


def _estimator_that_saw_the_box() -> SlamEstimator:
    s = 3.0
    walls = (Wall((-1, -1.5), (s, -1.5)), Wall((s, -1.5), (s, 1.5)), Wall((s, 1.5), (-1, 1.5)),
             Wall((-1, 1.5), (-1, -1.5)), Wall((0.5, 0.8), (1.2, 0.8)))
    world = World(walls=walls, boxes=(Box("box", (0.1, 0.1, 0.12), (*BOX_XY, -0.06)),),
                  start_pose=(0.0, 0.0, 0.0), lidar_noise=0.005)
    robot = KinematicSim(world)
    est = SlamEstimator(robot, robot.params, world.start_pose)
    dt = 0.02
    for k in range(round(6.0 / dt)):  # drive towards the box, turning a little
        robot.command_base_velocity(0.15, 0.15 * math.sin(0.5 * k * dt))
        robot.advance(dt)
        est.update(robot.wheel_joint_positions(), robot.time)
    return est


def _near_box(est: SlamEstimator, xy: np.ndarray = BOX_XY) -> int:
    pts = est.grid.occupied_points()
    return int((np.linalg.norm(pts - xy, axis=1) < 0.15).sum())


def test_a_cleared_area_leaves_the_map_and_moves_with_its_keyframe():
    est = _estimator_that_saw_the_box()
    assert len(est.slam.keyframes) >= 3
    assert _near_box(est) >= 2  # the lidar mapped the box
    version = est.map_version
    est.clear_area(BOX_XY, 0.116)
    assert _near_box(est) == 0 and est.map_version == version + 1
    # In a rebuild the disc is where the newest keyframe at the time of clearing puts it:
    # the keyframe moved by 10 cm and 0.1 rad, the disc with it.
    poses = est.slam.keyframe_poses()
    (n, centre, radius), = est._clearings_at(poses)
    assert n == len(poses) and radius == pytest.approx(0.116)
    np.testing.assert_allclose(centre, BOX_XY, atol=1e-9)
    moved = poses.copy()
    moved[-1] += (0.1, 0.0, 0.1)
    (_, centre, _), = est._clearings_at(moved)
    x, y, _ = poses[-1]
    d = BOX_XY - (x, y)
    rot = np.array([[math.cos(0.1), -math.sin(0.1)], [math.sin(0.1), math.cos(0.1)]])
    np.testing.assert_allclose(centre, (x + 0.1, y) + rot @ d, atol=1e-9)
    for bad, what in (((np.nan, 0.0), "centre"), ((1.0, 2.0, 3.0), "centre")):
        with pytest.raises(ValueError, match=what):
            est.clear_area(bad, 0.1)
    with pytest.raises(ValueError, match="radius"):
        est.clear_area(BOX_XY, math.inf)


def test_a_rebuilt_map_keeps_the_cleared_area_clear():
    est = _estimator_that_saw_the_box()
    est.clear_area(BOX_XY, 0.116)
    # A loop closure rebuilds the grid from every keyframe, those that saw the box too.
    est.slam.map_revision += 1
    est._grid_poses = est._grid_poses + (0.05, 0.0, 0.0)  # the keyframes "moved": rebuild
    est._update_map()
    assert _near_box(est) == 0
    assert len(est.grid.occupied_points()) > 100  # the walls are mapped again
