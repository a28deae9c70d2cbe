"""Mission I's navigator with a depth camera: low obstacles that no marker identified are
remembered from depth images and kept clear of (DWA obstacles, cost map); identified
objects and the cup are not; without a depth image the navigator works as before."""

from __future__ import annotations

import numpy as np
import py_trees

from taskprio.interface import NotAvailableError
from taskprio.missions import build_tree, load_scenario
from taskprio.missions.context import MissionContext
from taskprio.sim.kinematic import KinematicSim
from tests.navigation.test_depth_obstacles import synthetic_depth


def _nav(depth=None):
    py_trees.blackboard.Blackboard.clear()
    sc = load_scenario(mission="I")
    robot = KinematicSim(sc.world)
    if depth is not None:
        robot.depth_image = depth  # type: ignore[method-assign]
    ctx = MissionContext(robot, sc, out=None)
    build_tree(ctx)
    nav = ctx.integration[0]  # type: ignore[attr-defined]
    ctx.update_state()
    return ctx, nav


def test_depth_obstacle_is_kept_clear_of_until_identified():
    ctx, nav = _nav()
    cam = ctx.robot.camera_info()
    ctx.robot.depth_image = lambda: synthetic_depth(face_x=0.9, camera=cam)
    assert nav.observe_depth(force=True) and nav.depth_available
    pose = ctx.base_pose
    ahead = pose[:2] + 0.9 * np.array([np.cos(pose[2]), np.sin(pose[2])])
    low = nav.depth_obstacles()
    assert len(low) > 0 and np.linalg.norm(low - ahead, axis=1).max() < 0.1
    # The DWA's obstacles hold them, and the cost map marks them (not traversable).
    obstacles = nav.obstacles()
    assert min(np.linalg.norm(obstacles - ahead, axis=1)) < 0.05
    cm = nav.costmap()
    assert not cm.is_traversable(ahead)[0]
    # Identified (its marker read): it is a known object now, its depth cells are gone;
    # excluded (being picked), nothing of it is in the DWA's obstacles.
    nav.set_object("object 7", ahead + 0.05 * (ahead - pose[:2]) / 0.9)
    assert len(nav.depth) == 0
    nav.observe_depth(force=True)
    assert len(nav.depth) == 0
    clear = nav.obstacles(exclude="object 7")
    assert len(clear) == 0 or min(np.linalg.norm(clear - ahead, axis=1)) > 0.15
    # Picked and forgotten: no obstacle is left behind where it stood.
    nav.set_object("object 7", None)
    assert not any(np.linalg.norm(nav.obstacles() - ahead, axis=1) < 0.1)


def test_floor_seen_again_clears_and_the_cost_map_follows():
    ctx, nav = _nav()
    cam = ctx.robot.camera_info()
    ctx.robot.depth_image = lambda: synthetic_depth(face_x=0.9, camera=cam)
    nav.observe_depth(force=True)
    before = nav.costmap()
    ctx.robot.depth_image = lambda: synthetic_depth(camera=cam)
    nav.observe_depth(force=True)
    assert len(nav.depth) == 0 and nav.costmap() is not before


def test_no_depth_image_is_named_once_and_changes_nothing():
    ctx, nav = _nav()

    def none():
        raise NotAvailableError("no depth here")

    ctx.robot.depth_image = none
    said = []
    ctx.say = said.append  # type: ignore[method-assign]
    assert not nav.observe_depth(force=True)
    assert nav.depth_available is False and not nav.observe_depth(force=True)
    assert len(said) == 1 and "no depth image" in said[0]
    assert len(nav.depth_obstacles()) == 0


def test_kinematic_robot_has_no_depth_image():
    _, nav = _nav()
    assert not nav.observe_depth(force=True)


def test_bad_depth_frames_are_skipped_and_named_and_faults_propagate():
    import pytest

    from taskprio.interface import RobotFaultError

    ctx, nav = _nav()
    said = []
    ctx.say = said.append  # type: ignore[method-assign]
    ctx.robot.depth_image = lambda: np.zeros((3, 4))
    assert nav.observe_depth(force=True) and nav.depth_available
    assert nav.observe_depth(force=True)
    assert nav.depth_bad_frames == 2 and len(said) == 1 and "depth image is" in said[0]
    assert ctx.extra_summary["depth_bad_frames"] == 2 and len(nav.depth) == 0

    def fault():
        raise RobotFaultError("bumper")

    ctx.robot.depth_image = fault
    with pytest.raises(RobotFaultError):
        nav.observe_depth(force=True)
