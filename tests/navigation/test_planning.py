"""OMPL global planner and the DWA local controller."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from taskprio.navigation.costmap import CostMap
from taskprio.navigation.dwa import DwaConfig, DwaStatus, DynamicWindow
from taskprio.navigation.planner import PathPlanner, PlanStatus, path_blocked
from taskprio.robots.params import TURTLEBOT
from taskprio.sim.kinematic import KinematicSim
from taskprio.sim.world import CylinderObstacle, Wall, World
from tests.navigation.rooms import room, true_grid, wall_distance

R = TURTLEBOT.body_radius


@pytest.fixture(scope="module")
def room_map():
    w = room()
    g = true_grid(w)
    return w, g, CostMap(g)


def test_planned_paths_pass_the_blocked_check_of_the_same_map(room_map):
    """Every edge OMPL accepts lies in traversable cells, so path_blocked (which checks at
    other points) agrees: before the planner's validity square, about 4 % of plans cut a
    blocked cell's corner between two of OMPL's checked points."""
    _, _, cm = room_map
    planner = PathPlanner()
    goals = [(5.0, 5.4), (1.0, 5.4), (3.0, 3.0), (5.3, 0.6)]
    for k in range(200):
        plan = planner.plan(cm, (1.2, 1.4), goals[k % 4])
        assert plan.ok, plan.message
        assert path_blocked(cm, plan.path) is None, f"plan {k} to {goals[k % 4]}"


@pytest.mark.parametrize("goal", [(5.0, 5.4), (1.0, 5.4), (3.0, 3.0), (5.3, 0.6)])
def test_paths_keep_the_footprint_clear(room_map, goal):
    w, _, cm = room_map
    plan = PathPlanner().plan(cm, (1.2, 1.4), goal, goal_yaw=0.5)
    assert plan.ok, plan.message
    assert np.allclose(plan.path[0], (1.2, 1.4)) and np.allclose(plan.path[-1], goal)
    assert np.max(np.linalg.norm(np.diff(plan.path, axis=0), axis=1)) <= 0.1 + 1e-9
    # Densely along every segment: the round footprint never touches a wall or a post.
    dense = np.vstack([a + (b - a) * t for a, b in zip(plan.path[:-1], plan.path[1:],
                                                      strict=True)
                       for t in np.linspace(0, 1, 10)[:, None]])
    assert wall_distance(w, dense).min() > R
    assert path_blocked(cm, plan.path) is None
    assert plan.goal_yaw == 0.5


def test_named_failures(room_map):
    _w, _g, cm = room_map
    pl = PathPlanner(time_limit=0.2)
    assert pl.plan(cm, (2.0, 2.05), (5.0, 5.0)).status is PlanStatus.START_IN_COLLISION
    assert pl.plan(cm, (1.2, 1.4), (4.0, 3.0)).status is PlanStatus.GOAL_IN_COLLISION
    assert pl.plan(cm, (1.2, 1.4), (9.0, 9.0)).status is PlanStatus.GOAL_IN_COLLISION
    # A goal in a closed pocket: answered without searching.
    pocket = (Wall((4.0, 4.8), (6.0, 4.8)), Wall((4.0, 4.8), (4.0, 6.0)))
    g2 = true_grid(World(walls=room().walls + pocket))
    res = pl.plan(CostMap(g2), (1.2, 1.4), (5.0, 5.5))
    assert res.status is PlanStatus.GOAL_UNREACHABLE and res.message and not res.ok
    with pytest.raises(ValueError, match="goal"):
        pl.plan(cm, (1.2, 1.4), (np.nan, 1.0))
    # A start inside the safety margin (but not touching) is planned from nearby.
    near_wall = (0.22, 3.0)
    ok = pl.plan(cm, near_wall, (1.0, 3.0))
    assert ok.ok and np.allclose(ok.path[0], near_wall)


def test_replanning_check_sees_a_new_obstacle(room_map):
    w, _, cm = room_map
    plan = PathPlanner().plan(cm, (1.2, 1.4), (5.0, 1.4))
    assert plan.ok
    # A post dropped onto the path where it crosses x = 3 m.
    post = plan.path[np.argmin(np.abs(plan.path[:, 0] - 3.0))]
    blocked_world = World(walls=w.walls, obstacles=w.obstacles + (CylinderObstacle(
        tuple(post), 0.15),))
    cm2 = CostMap(true_grid(blocked_world))
    k = path_blocked(cm2, plan.path)
    assert k is not None and np.linalg.norm(plan.path[k] - post) < 0.6
    assert path_blocked(cm2, plan.path, start_index=len(plan.path) - 3) is None
    assert PathPlanner().plan(cm2, (1.2, 1.4), (5.0, 1.4)).ok


def test_a_seeded_planner_plans_the_same_paths_whatever_ran_before(room_map):
    """The k-th plan of a planner with a seed is the same in every run: other planners'
    (seeded or not) plans in between change nothing. Different seeds give other paths."""
    _, _, cm = room_map

    def three(seed: int | None) -> list[np.ndarray]:
        planner = PathPlanner(seed=seed)
        return [planner.plan(cm, (1.2, 1.4), goal).path for goal in ((5.0, 5.4), (1.0, 5.4),
                                                                        (5.0, 5.4))]

    first = three(1)
    for _ in range(3):
        PathPlanner(seed=None).plan(cm, (1.2, 1.4), (3.0, 3.0))
    again = three(1)
    for a, b in zip(first, again, strict=True):
        assert a.shape == b.shape and np.array_equal(a, b)
    assert not np.array_equal(first[0], first[2]) or first[0].shape != first[2].shape
    other = three(2)
    assert any(a.shape != b.shape or not np.array_equal(a, b)
               for a, b in zip(first, other, strict=True))


def test_the_search_budget_is_work_not_time_so_a_slow_machine_plans_the_same(
        room_map, monkeypatch):
    """A search ends after ``max_checks`` validity checks, whatever the clock says: on a
    machine three times slower (its clock, seen from the planner, runs three times as
    fast) the same seeded queries give the same paths, and a budget too small for a way
    through the room fails the same way, naming it. (With a time budget a sweep's run
    failed where the same layout, run alone, succeeded.)"""
    import time

    _, _, cm = room_map
    goals = ((5.0, 5.4), (1.0, 5.4))

    def plans(max_checks: int) -> list:
        planner = PathPlanner(seed=3, max_checks=max_checks, grid_fallback=False)
        return [planner.plan(cm, (1.2, 1.4), goal) for goal in goals]

    fast = plans(500_000)
    tight = plans(40)
    real = time.perf_counter
    monkeypatch.setattr(time, "perf_counter", lambda: 3.0 * real())
    slow = plans(500_000)
    tight_slow = plans(40)
    monkeypatch.undo()
    for a, b in zip(fast, slow, strict=True):
        assert a.ok and b.ok and np.array_equal(a.path, b.path)
    for a, b in zip(tight, tight_slow, strict=True):
        assert a.status is b.status is PlanStatus.NO_PATH
        # The budget is checked between iterations: a few more checks than it, the same.
        checks = a.message.split(" state checks")[0]
        assert checks.startswith("OMPL found no path in ") and b.message.startswith(checks)
        assert 40 <= int(checks.rsplit(" ", 1)[1]) < 400
    with pytest.raises(ValueError, match="max_checks"):
        PathPlanner(max_checks=0)


def _drive(world: World, path: np.ndarray, goal_yaw: float | None, steps: int = 500,
           config: DwaConfig | None = None):
    sim = KinematicSim(world)
    dwa = DynamicWindow(config=config)
    dwa.set_path(path, goal_yaw)
    min_clear = math.inf
    cmd = None
    for _ in range(steps):
        pose = sim.ground_truth_pose()
        min_clear = min(min_clear, float(wall_distance(world, pose[None, :2])[0]) - R)
        cmd = dwa.step(pose, sim.lidar_scan())
        assert math.isfinite(cmd.v) and math.isfinite(cmd.w)
        assert 0.0 <= cmd.v <= TURTLEBOT.max_linear_velocity + 1e-9
        assert abs(cmd.w) <= TURTLEBOT.max_angular_velocity + 1e-9
        if cmd.status is not DwaStatus.MOVING:
            break
        sim.command_base_velocity(cmd.v, cmd.w)
        sim.advance(dwa.config.dt)
    return sim.ground_truth_pose(), cmd, min_clear


CLUTTER = World(
    obstacles=tuple(CylinderObstacle(c, 0.1) for c in
                    [(1.0, 0.1), (1.6, -0.4), (2.0, 0.35), (2.7, -0.1), (3.2, 0.5)]),
    walls=(Wall((-0.5, -1.2), (4.5, -1.2)), Wall((-0.5, 1.2), (4.5, 1.2))),
)


def test_dwa_reaches_goal_in_clutter_without_collision():
    """Planned with the DWA's comfort margin (as mission I plans first), every path OMPL
    gives is driven to the goal: six of them (one planner's first six). At the cost map's
    default 5 cm, about 3 paths in 100 squeeze between two posts where the DWA stops short
    and says so; the navigator then relaxes the DWA's margins."""
    cm = CostMap(true_grid(CLUTTER, (-0.6, -1.3), (5.2, 2.6)),
                 safety_margin=DwaConfig().comfort_margin)
    for _ in range(6):
        plan = PathPlanner().plan(cm, (0.0, 0.0), (4.0, 0.0), goal_yaw=1.0)
        assert plan.ok
        pose, cmd, min_clear = _drive(CLUTTER, plan.path, 1.0)
        assert cmd.status is DwaStatus.GOAL_REACHED, (cmd.message, plan.path.round(2).tolist())
        assert np.linalg.norm(pose[:2] - (4.0, 0.0)) <= 0.1
        assert abs(pose[2] - 1.0) < 0.1
        assert min_clear > 0.0


def test_dwa_squeezes_through_a_gap_tighter_than_its_comfort_margin():
    """A path (one OMPL gave) between two posts that leave the body 8 cm on either side,
    below the 10 cm comfort margin: the base used to creep to a halt in front of the gap,
    every arc into it scoring below standing; with no progress the comfort margin gives
    way to the safety margin and the base drives through."""
    path = np.array([(0.0, 0.0), (0.8, 0.42), (1.65, 0.63), (2.28, 0.74), (2.43, 0.3),
                     (2.34, 0.03), (2.32, -0.46), (2.96, -0.42), (4.0, 0.0)])
    dense = np.vstack([a + (b - a) * t for a, b in itertools.pairwise(path)
                       for t in np.linspace(0, 1, 10, endpoint=False)[:, None]] + [path[-1:]])
    pose, cmd, min_clear = _drive(CLUTTER, dense, 1.0)
    assert cmd.status is DwaStatus.GOAL_REACHED, cmd.message
    assert np.linalg.norm(pose[:2] - (4.0, 0.0)) <= 0.1 and min_clear > 0.0
    _pose, stiff, _ = _drive(CLUTTER, dense, 1.0, config=DwaConfig(comfort_patience=1e6))
    assert stiff.status is DwaStatus.STUCK  # the halt in front of the gap, without it


def test_dwa_keeps_to_the_path_round_a_corner_it_would_cut():
    """Between two boxes (rims 9 cm round their centres, as mission I keeps them) the path
    bends north past one box's corner; the base stands 8 cm off the path towards that
    corner (a sweep layout's run). Aiming at the carrot 0.5 m ahead cut the corner: every
    arc towards it came within the margin, and the base stood there until its replans ran
    out. The carrot the straight line reaches keeps it on the path, and it gets past."""
    path = np.array([(0.363, 2.347), (0.652, 2.4), (0.748, 2.417), (0.91, 2.6),
                     (0.895, 2.787), (0.85, 3.348), (0.79, 4.096)])
    dense = np.vstack([a + (b - a) * t for a, b in itertools.pairwise(path)
                       for t in np.linspace(0, 1, 5, endpoint=False)[:, None]] + [path[-1:]])
    ring = 0.0907 * np.column_stack([np.cos(np.linspace(0, 2 * np.pi, 12)),
                                     np.sin(np.linspace(0, 2 * np.pi, 12))])
    wall = np.column_stack([np.full(60, 0.02), np.linspace(1.6, 3.4, 60)])
    points = np.vstack([ring + (0.56, 2.73), ring + (0.87, 2.08), wall])
    dwa = DynamicWindow(config=DwaConfig(safety_margin=0.03, comfort_margin=0.05))
    dwa.set_path(dense, None)
    pose = np.array([0.44, 2.45, 0.30])
    tree = cKDTree(points)
    least = math.inf
    for _ in range(400):
        cmd = dwa.step(pose, points)
        if cmd.status is not DwaStatus.MOVING:
            break
        pose = pose + 0.1 * np.array([cmd.v * math.cos(pose[2]), cmd.v * math.sin(pose[2]),
                                      cmd.w])
        least = min(least, float(dwa._clearance(tree, pose[None, None, :])[0, 0]))
    assert cmd.status is DwaStatus.GOAL_REACHED, cmd.message
    assert least >= 0.03 - 1e-3


def test_dwa_avoids_an_unmapped_post_or_reports_stuck():
    # The path runs straight through a post the map did not have: the robot must not hit
    # it; it either gets round or stops and says it is stuck.
    path = np.column_stack([np.linspace(0, 4, 41), np.zeros(41)])
    _pose, cmd, min_clear = _drive(CLUTTER, path, None)
    assert min_clear > 0.0
    assert cmd.status in (DwaStatus.GOAL_REACHED, DwaStatus.STUCK)


def test_dwa_reports_stuck_in_a_dead_end():
    world = World(walls=(Wall((-0.5, -0.4), (1.0, -0.4)), Wall((-0.5, 0.4), (1.0, 0.4)),
                         Wall((0.8, -0.4), (0.8, 0.4))))
    path = np.column_stack([np.linspace(0, 3, 31), np.zeros(31)])
    _pose, cmd, min_clear = _drive(world, path, None)
    assert cmd.status is DwaStatus.STUCK and cmd.message
    assert cmd.v == 0.0 and cmd.w == 0.0
    assert min_clear > 0.0


def test_dwa_bad_input():
    dwa = DynamicWindow()
    with pytest.raises(RuntimeError, match="before set_path"):
        dwa.step((0.0, 0.0, 0.0), None)
    with pytest.raises(ValueError, match="path"):
        dwa.set_path(np.zeros((0, 2)))
    dwa.set_path(np.array([[1.0, 0.0]]))
    with pytest.raises(ValueError, match="pose"):
        dwa.step((np.nan, 0.0, 0.0), None)
    # A NaN-only scan is no obstacle information at all, not a crash.
    assert dwa.step((0.0, 0.0, 0.0), np.full((5, 2), np.nan)).status is DwaStatus.MOVING


def test_dwa_turns_in_place_the_way_that_keeps_the_platform_clear():
    from taskprio.navigation.footprint import Disc, Footprint

    fp = Footprint(TURTLEBOT)
    # A point (say a box corner) beside the platform, where it would sweep turning the
    # short way to -pi/2; the body itself is 7 cm from it.
    a = math.radians(165.0)
    point = 0.245 * np.array([math.cos(a), math.sin(a)])
    dwa = DynamicWindow()
    dwa.set_path(np.array([[0.0, 0.0]]), goal_yaw=-math.pi / 2)
    pose = np.zeros(3)
    cmd = None
    for _ in range(400):
        cmd = dwa.step(pose, point[None, :])
        assert fp.clearance(pose, [Disc(*point, 0.0)]) > 0.0
        if cmd.status is not DwaStatus.MOVING:
            break
        pose = pose + np.array([cmd.v * math.cos(pose[2]) * 0.1,
                                cmd.v * math.sin(pose[2]) * 0.1, cmd.w * 0.1])
    assert cmd.status is DwaStatus.GOAL_REACHED
    assert abs(math.remainder(pose[2] + math.pi / 2, 2 * math.pi)) < 0.1
    # Boxed in: points all round, 7 cm from the body, except where the platform is now;
    # the platform would sweep through them turning either way: it says so.
    angles = np.radians(np.arange(-100.0, 150.0, 3.0))
    ring = 0.245 * np.column_stack([np.cos(angles), np.sin(angles)])
    dwa.set_path(np.array([[0.0, 0.0]]), goal_yaw=math.pi / 2)
    assert not dwa.cannot_turn_at_goal
    cmd = dwa.step(np.zeros(3), ring)
    assert cmd.status is DwaStatus.STUCK and "turn" in cmd.message
    assert dwa.cannot_turn_at_goal  # at the goal: another spot, not backing, is the way out
    dwa.set_path(np.array([[0.0, 0.0], [1.0, 0.0]]))
    assert not dwa.cannot_turn_at_goal


def test_path_distance_goes_round_walls_not_through_them():
    # A wall from x = 0 to 4.5 at y = 3: from (1, 2) to (1, 4) the straight line is 2 m,
    # the way round the wall's open east end about 8 m.
    w = World(walls=(Wall((0, 0), (6, 0)), Wall((6, 0), (6, 6)), Wall((6, 6), (0, 6)),
                     Wall((0, 6), (0, 0)), Wall((0, 3), (4.5, 3))))
    cm = CostMap(true_grid(w))
    d = cm.path_distance(np.array([1.0, 2.0]))
    at = lambda xy: float(d[tuple(cm.cells(np.array(xy))[0])])  # noqa: E731
    assert at((1.0, 2.0)) == 0.0
    assert at((3.0, 2.0)) == pytest.approx(2.0, abs=0.06)
    assert 7.0 < at((1.0, 4.0)) < 8.5
    assert math.isinf(at((1.0, 3.0)))  # inside the wall
    assert np.isinf(cm.path_distance(np.array([1.0, 3.0]))).all()  # source not traversable


def test_dwa_turn_clearance_sees_the_platform_sweep_into_a_post():
    # A post 0.23 m ahead-left of the base centre: the body clears it by 5 cm, but the
    # platform behind the body swings out to about 0.25 m as the base turns in place.
    dwa = DynamicWindow(TURTLEBOT)
    a = math.radians(15.0)
    post = 0.23 * np.array([[math.cos(a), math.sin(a)]])
    pose = np.array([0.0, 0.0, 0.0])
    now = dwa.turn_clearance(pose, post, 0.0)
    assert now == pytest.approx(0.23 - TURTLEBOT.body_radius, abs=1e-9)
    assert dwa.turn_clearance(pose, post, 2 * math.pi) < 0.0
    assert dwa.turn_clearance(pose, post, 0.3) == pytest.approx(now, abs=1e-9)
    assert math.isinf(dwa.turn_clearance(pose, None, 1.0))
    with pytest.raises(ValueError, match="sweep"):
        dwa.turn_clearance(pose, post, math.nan)


def test_dwa_turning_round_to_a_path_behind_is_not_stuck():
    # A path straight behind the robot, a slow yaw rate: turning round takes longer than
    # the stuck time, and the way left does not shrink meanwhile.
    dwa = DynamicWindow(TURTLEBOT, DwaConfig(stuck_time=2.0), max_angular_velocity=0.4)
    dwa.set_path(np.array([[-0.1 * k, 0.0] for k in range(31)]))
    pose, statuses = np.array([0.0, 0.0, 0.0]), []
    for _ in range(400):
        cmd = dwa.step(pose, None)
        statuses.append(cmd.status)
        if cmd.status is not DwaStatus.MOVING:
            break
        pose = pose + dwa.config.dt * np.array([cmd.v * math.cos(pose[2]),
                                                 cmd.v * math.sin(pose[2]), cmd.w])
    assert DwaStatus.STUCK not in statuses
    assert statuses[-1] is DwaStatus.GOAL_REACHED


def test_dwa_straight_clearance_backwards_sees_the_platform():
    # A wall 0.40 m behind the base centre: the platform's back edge (0.22 m behind) is
    # about 0.17 m from it (the discs that cover the platform), so backing 0.1 m leaves
    # 7 cm and backing 0.2 m overlaps.
    dwa = DynamicWindow(TURTLEBOT)
    wall = np.column_stack([np.full(41, -0.40), np.linspace(-1.0, 1.0, 41)])
    pose = np.array([0.0, 0.0, 0.0])
    now = dwa.straight_clearance(pose, wall, 0.0)
    assert 0.15 < now < 0.19
    assert dwa.straight_clearance(pose, wall, -0.1) == pytest.approx(now - 0.1, abs=2e-3)
    assert dwa.straight_clearance(pose, wall, -0.2) < 0.0
    assert dwa.straight_clearance(pose, wall, 0.5) == pytest.approx(now, abs=1e-9)
    with pytest.raises(ValueError, match="distance"):
        dwa.straight_clearance(pose, wall, math.inf)


def test_dwa_arc_clearance_backwards_matches_the_straight_check_and_sees_a_turn():
    # The same wall 0.40 m behind: reversing at 0.1 m/s for 1 s is the straight 0.1 m
    # back; reversing while turning swings the platform (behind the body, to its right)
    # round, so the clearance differs from the straight one; forwards keeps it.
    dwa = DynamicWindow(TURTLEBOT)
    wall = np.column_stack([np.full(41, -0.40), np.linspace(-1.0, 1.0, 41)])
    pose = np.array([0.0, 0.0, 0.0])
    now = dwa.straight_clearance(pose, wall, 0.0)
    assert dwa.arc_clearance(pose, wall, -0.1, 0.0, 1.0) == pytest.approx(
        dwa.straight_clearance(pose, wall, -0.1), abs=2e-3)
    assert dwa.arc_clearance(pose, wall, 0.1, 0.0, 1.0) == pytest.approx(now, abs=1e-9)
    assert dwa.arc_clearance(pose, wall, -0.1, 0.5, 1.0) != pytest.approx(
        dwa.arc_clearance(pose, wall, -0.1, 0.0, 1.0), abs=5e-3)
    assert dwa.arc_clearance(pose, wall, -0.3, 0.0, 1.0) < 0.0
    assert dwa.arc_clearance(pose, None, -0.3, 0.0, 1.0) == math.inf
    with pytest.raises(ValueError, match="w must be finite"):
        dwa.arc_clearance(pose, wall, -0.1, math.nan, 1.0)


@pytest.mark.parametrize("rotate", [None, 0.35])
def test_dwa_turns_to_a_path_at_a_right_angle_first_when_told(rotate):
    # The path leaves at a right angle to the heading. With rotate_heading the base turns
    # (moving no faster than rotate_speed) until the carrot is within 0.35 rad, and only
    # then drives: a camera looking ahead sees the way first. Without, it drives an arc.
    dwa = DynamicWindow(TURTLEBOT, DwaConfig(rotate_heading=rotate))
    dwa.set_path(np.array([[0.0, 0.1 * k] for k in range(21)]))
    pose, swept = np.array([0.0, 0.0, 0.0]), []
    for _ in range(300):
        cmd = dwa.step(pose, None)
        if cmd.status is not DwaStatus.MOVING:
            break
        ahead = (0.0, min(pose[1] + 0.5, 2.0))  # the carrot, near enough
        facing = abs(math.remainder(math.atan2(ahead[1] - pose[1], ahead[0] - pose[0])
                                    - pose[2], 2 * math.pi))
        swept.append((facing, cmd.v))
        pose = pose + dwa.config.dt * np.array([cmd.v * math.cos(pose[2]),
                                                 cmd.v * math.sin(pose[2]), cmd.w])
    assert cmd.status is DwaStatus.GOAL_REACHED
    fast_while_off = max(v for facing, v in swept if facing > 0.45)
    if rotate is None:
        assert fast_while_off > 0.1
    else:
        assert fast_while_off <= dwa.config.rotate_speed + 1e-9


# ----------------------------------------------------------------------------- grid search
def _slot_map(width: float) -> CostMap:
    """A wall across a 3 m x 3 m room at y = 1.5 with one slot ``width`` wide at x = 1.5."""
    w = World(walls=(Wall((0, 0), (3, 0)), Wall((3, 0), (3, 3)), Wall((3, 3), (0, 3)),
                     Wall((0, 3), (0, 0)), Wall((0, 1.5), (1.5 - width / 2, 1.5)),
                     Wall((1.5 + width / 2, 1.5), (3, 1.5))))
    return CostMap(true_grid(w, (-0.2, -0.2), (3.4, 3.4)), safety_margin=0.05)


def test_the_grid_search_finds_a_slot_the_sampling_planner_misses_in_its_budget():
    from taskprio.navigation.grid_path import grid_path, segment_clear

    cm = _slot_map(0.56)  # a slot a few cells wide for the footprint's centre
    start, goal = np.array([0.5, 0.5]), np.array([2.5, 2.5])
    assert cm.connected(start, goal)
    starved = PathPlanner(max_checks=30, grid_fallback=False).plan(cm, start, goal)
    assert starved.status is PlanStatus.NO_PATH
    plan = PathPlanner(max_checks=30).plan(cm, start, goal)
    assert plan.ok and "planned on the grid" in plan.message
    assert np.allclose(plan.path[0], start) and np.allclose(plan.path[-1], goal)
    assert path_blocked(cm, plan.path) is None
    crossing = plan.path[np.argmin(np.abs(plan.path[:, 1] - 1.5))]
    assert abs(crossing[0] - 1.5) < 0.28
    raw = grid_path(cm, start, goal)
    assert raw is not None and len(raw) <= 6  # shortcut to a few straight legs
    assert all(segment_clear(cm, a, b) for a, b in itertools.pairwise(raw))
    # Not joined: no path (and the planner names it before searching).
    closed = _slot_map(0.3)
    assert grid_path(closed, start, goal) is None
    assert PathPlanner().plan(closed, start, goal).status is PlanStatus.GOAL_UNREACHABLE


def test_the_grid_search_does_not_cut_a_blocked_corner():
    from taskprio.navigation.grid_path import grid_path
    from taskprio.navigation.occupancy_grid import OccupancyGrid

    # Two free cells that touch only at a corner: 8-connected, not passable.
    g = OccupancyGrid((0.0, 0.0), (1.0, 1.0), resolution=0.1)
    g.log_odds[:] = g.clamp
    g.log_odds[2:5, 2:5] = -g.clamp
    g.log_odds[5:8, 5:8] = -g.clamp
    cm = CostMap(g, footprint_radius=0.0, safety_margin=0.0)
    a, b = np.array([0.35, 0.35]), np.array([0.65, 0.65])
    assert cm.connected(a, b)  # the regions' labels join at the corner
    assert grid_path(cm, a, b) is None
    assert grid_path(cm, a, np.array([0.25, 0.45])) is not None
