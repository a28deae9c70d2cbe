"""Mission I's base recoveries (missions/recovery.py) and the base-clearance task in its
whole-robot motions: backing away from a box just placed in a corner, the guard's count
of stops, and the controller hierarchy with the clearance task first."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
from py_trees.common import Status

from taskprio.missions.controllers import ControllerBuilder
from taskprio.missions.goal import Goal
from taskprio.missions.recovery import BackAway
from taskprio.missions.scenario import ControllerSettings
from taskprio.navigation.footprint import Disc
from taskprio.robots import SwiftPro, TurtlebotSwiftPro
from taskprio.robots.params import TURTLEBOT
from taskprio.sim.world import Wall
from taskprio.tasks import BaseClearanceTask
from tests.missions.test_navigation_near_walls import navigator, room_with


def back_away(world, pose, place, distance=0.5, ticks=400):
    nav, ctx = navigator(world, pose)
    ctx.subtasks = []
    ctx.settings.subtask_timeout_s = 30.0
    ctx.fail = lambda reason: ctx.events.append(f"FAIL {reason}")
    nav.set_object("placed 1", place)  # the box just put down
    behaviour = BackAway("Back away from the place", ctx, lambda: np.array(place), nav,
                         distance)
    behaviour.initialise()
    status = Status.RUNNING
    for _ in range(ticks):
        status = behaviour.update()
        if status is not Status.RUNNING:
            break
        ctx.step()
    return status, nav, ctx


def test_after_placing_in_a_corner_the_base_backs_away_to_room_to_turn():
    # The box was put down 0.36 m from two walls of a corner, the base facing it a cup's
    # reach away (0.27 m): a turn in place there sweeps the platform into the box. Backing
    # away along the way it came, it stands 0.5 m from the box with room to turn.
    place = (5.64, 5.64)
    a = math.radians(-135.0)
    pose = (place[0] + 0.27 * math.cos(a), place[1] + 0.27 * math.sin(a), a + math.pi)
    world = room_with()
    nav, _ = navigator(world, pose)
    nav.set_object("placed 1", place)
    assert nav.turn_room(np.array(pose), nav.obstacles()) < 0.0  # no room to turn there
    status, nav, ctx = back_away(world, pose, place)
    assert status is Status.SUCCESS
    here = ctx.base_pose
    assert np.hypot(*(here[:2] - place)) >= 0.49
    assert nav.turn_room(here, nav.obstacles()) > nav.hard_margin
    assert ctx.min_clearance > 0.1


def test_with_a_wall_behind_it_backs_away_only_as_far_as_is_clear():
    # The base between the box and a wall 0.22 m behind its platform: it reverses until the
    # next second of the reverse arc would come within the hard margin, says so, and
    # succeeds (the navigator's recoveries take over), never touching the wall.
    place = (3.0, 0.72)
    pose = (3.0, 0.45, math.pi / 2)  # facing the box (north), the wall y = 0 behind
    status, nav, ctx = back_away(room_with(), pose, place)
    assert status is Status.SUCCESS
    assert any("no clear way back" in e for e in ctx.events), ctx.events
    assert ctx.min_clearance >= nav.hard_margin - 0.005


def test_the_guard_counts_its_stops():
    world = room_with()
    x = 6.0 - TURTLEBOT.body_radius - 0.04
    nav, _ = navigator(world, (x, 3.0, 0.0))
    zeta = np.array([0.2, 0.1, 0.3, -0.2, 0.1, 0.0])
    for _ in range(3):  # one stretch of stopping: one stop
        nav.guard(zeta)
    nav.guard(np.array([-0.2, 0.0, 0.0, 0.0, 0.0, 0.0]))  # backing away passes
    assert nav.stop_guard.stops == 1


def builder() -> ControllerBuilder:
    return ControllerBuilder(ControllerSettings(), TurtlebotSwiftPro(), SwiftPro(),
                             TURTLEBOT.arm_mount_yaw)


def test_whole_robot_hierarchies_start_with_the_base_clearance_when_points_are_given():
    state = SimpleNamespace(world_to_arm=lambda p: np.asarray(p), base_pose=np.zeros(3))
    b = builder()
    plain, _ = b.for_goal(Goal((1.0, 0.0, -0.2), controller="whole"), state)
    assert not any(isinstance(t, BaseClearanceTask) for t in plain.tasks)
    wall = np.column_stack([np.full(50, 0.5), np.linspace(-1, 1, 50)])
    source = [wall]
    b.clearance_points = lambda: source[0]
    b.obstacle = b.obstacle_around(np.array([1.0, 0.0]))
    whole, _ = b.for_goal(Goal((1.0, 0.0, -0.2), controller="whole"), state)
    assert [t.name for t in whole.tasks[:2]] == ["base_clearance", "obstacle"]
    assert whole.active_backend == "python"  # no compiled kernel for it: the reference
    np.testing.assert_array_equal(whole.tasks[0].points, wall)
    source[0] = wall + [0.1, 0.0]
    b.update_clearance(whole)
    np.testing.assert_array_equal(whole.tasks[0].points, source[0])
    arm, _ = b.for_goal(Goal((0.2, 0.0, -0.1), controller="arm"), state)
    assert not any(isinstance(t, BaseClearanceTask) for t in arm.tasks)
    turn = b.whole_controller([])
    assert turn.tasks[0].name == "base_clearance"
    # The body 0.42 m from the wall: off; 4 cm from it (inside the band): on.
    q = np.zeros(7)
    whole.step(q)
    assert whole.last.activations[0] == 0.0
    q[0] = 0.6 - TURTLEBOT.body_radius - 0.04  # (the wall moved to x = 0.6)
    zeta = whole.step(q)
    assert whole.last.activations[0] == 1.0 and zeta[0] < 0.0  # backs off the wall


def test_known_boxes_are_clearance_points_but_the_one_being_fetched():
    nav, _ = navigator(room_with(Wall((0, 3), (1, 3))), (3.0, 3.0, 0.0))
    nav.set_object("object 4", (4.0, 3.0))
    nav.set_object("placed 2", (2.0, 3.0))
    all_points = nav.obstacles()
    fetched = nav.obstacles(exclude="object 4")
    assert len(all_points) - len(fetched) == 12
    rim = Disc(4.0, 3.0, nav.object_radius)
    assert not np.any(np.isclose(np.hypot(*(fetched - rim.centre).T), rim.radius))
    assert np.any(np.isclose(np.hypot(*(fetched - [2.0, 3.0]).T), nav.object_radius))
    # A scan point on the fetched box (a lidar that sees it) is left out too.
    nav.estimator.scan_obstacles = lambda: np.array([[4.04, 3.0], [5.0, 3.0]])
    np.testing.assert_array_equal(nav.obstacles(exclude="object 4")[:1], [[5.0, 3.0]])
    assert len(nav.obstacles()) == 2 + 24


def test_the_box_in_the_cup_is_no_obstacle_to_the_base():
    # A box held in the cup crosses the lidar's plane in front of the body (MuJoCo, the
    # real robot): its points are left out of what the guard and the clearance task see,
    # the wall's are kept.
    nav, ctx = navigator(room_with(), (3.0, 3.0, 0.0))
    box = np.array([[3.30 + 0.05 * math.cos(a), 3.0 + 0.05 * math.sin(a)]
                    for a in np.linspace(0, 2 * math.pi, 8)])
    wall = np.column_stack([np.full(5, 3.7), np.linspace(2.8, 3.2, 5)])
    nav.estimator.scan_obstacles = lambda: np.vstack([box, wall])
    ctx.ee_position = lambda: np.array([3.31, 3.01, -0.2])
    assert len(nav.scan_points()) == 13  # nothing held: all seen
    zeta = np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert not np.any(nav.guard(zeta)[:2])  # the box 7 cm ahead would stop the base
    ctx.robot.object_held = True
    np.testing.assert_array_equal(nav.scan_points(), wall)
    np.testing.assert_array_equal(nav.obstacles(), wall)
    np.testing.assert_array_equal(nav.guard(zeta), zeta)  # the box ahead stops nothing
