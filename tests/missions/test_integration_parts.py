"""Mission I (integration) pieces that are cheap to check: its scenario and alias, bad
targets, the tree it builds, and SLAM as the context's state estimate."""

from __future__ import annotations

import numpy as np
import py_trees
import pytest

from taskprio.missions import ScenarioError, build_tree, load_scenario
from taskprio.missions.context import MissionContext
from taskprio.missions.slam_estimator import SlamEstimator
from taskprio.sim.kinematic import KinematicSim


def test_scenario_and_alias():
    sc = load_scenario(mission="integration")
    assert sc.name == "I"
    t = sc.targets
    assert t["marker_ids"] == [1, 2, 3] and len(t["places"]) == 3
    # The objects' positions are not targets; the world has the wanted ids and a distractor.
    ids = sorted(b.marker_id for b in sc.world.boxes)
    assert set(t["marker_ids"]) < set(ids)
    assert sc.world.wheel_radius_error != (0.0, 0.0) and sc.world.kinematic_camera


@pytest.mark.parametrize(
    ("targets", "fragment"),
    [("marker_ids = [1, 1]\nplaces = [[0, 0], [1, 1]]", "targets.marker_ids"),
     ("marker_ids = [1, 2]\nplaces = [[0, 0]]", "targets.places"),
     ("marker_ids = [1]\nplaces = [[0, 0, 0]]", "targets.places[0]"),
     ("marker_ids = [1]\nplaces = [[0, 0]]\nrequire_all = 1", "targets.require_all"),
     ("marker_ids = [1]\nplaces = [[0, 0]]\nspeed = 1", "targets.speed")],
)
def test_bad_targets(tmp_path, targets, fragment):
    path = tmp_path / "i.toml"
    path.write_text(f'[mission]\nname = "I"\n[targets]\n{targets}\n')
    with pytest.raises(ScenarioError, match=fragment.replace("[", r"\[").replace("]", r"\]")):
        load_scenario(path)


def test_tree_uses_the_slam_pose():
    py_trees.blackboard.Blackboard.clear()
    sc = load_scenario(mission="I")
    robot = KinematicSim(sc.world)
    ctx = MissionContext(robot, sc, out=None)
    root = build_tree(ctx)
    names = [n.name for n in root.iterate()]
    for name in ("Explore", "Watch for wanted markers", "Go to pick vicinity",
                 "Go to place vicinity", "Every wanted object placed"):
        assert name in names
    assert isinstance(ctx.dead_reckoning, SlamEstimator)
    # Drive straight for 2 s: the context's pose is the SLAM pose, close to the truth
    # although the encoders are biased.
    for _ in range(100):
        robot.command_base_velocity(0.2, 0.0)
        robot.advance(ctx.dt)
        ctx.update_state()
    est = ctx.dead_reckoning
    assert len(est.slam.keyframes) >= 2 and est.grid.free().sum() > 1000
    assert np.linalg.norm(ctx.base_pose[:2] - robot.ground_truth_pose()[:2]) < 0.03


@pytest.mark.parametrize("gap", [0.58, 1.0])
def test_navigator_plans_through_a_narrow_gap_with_the_narrow_margin(gap):
    # A wall across a 6 m room at y = 3 with one gap: 1 m leaves the normal 10 cm margin
    # beyond the body, 0.58 m only the narrow 5 cm (the base is 0.354 m wide).
    from types import SimpleNamespace

    from taskprio.missions.navigator import Navigator
    from taskprio.navigation.costmap import CostMap
    from taskprio.robots.params import TURTLEBOT
    from taskprio.sim.world import Wall, World
    from tests.navigation.rooms import true_grid

    a, b = 3.0 - gap / 2, 3.0 + gap / 2
    world = World(walls=(Wall((0, 0), (6, 0)), Wall((6, 0), (6, 6)), Wall((6, 6), (0, 6)),
                         Wall((0, 6), (0, 0)), Wall((0, 3), (a, 3)), Wall((b, 3), (6, 3))))
    grid = true_grid(world)
    start, goal = np.array([1.5, 1.5]), np.array([1.5, 4.5])
    ctx = SimpleNamespace(robot=SimpleNamespace(params=TURTLEBOT),
                          settings=SimpleNamespace(max_velocity=[0.3, 0.6, 1, 1, 1, 1]),
                          base_pose=np.array([*start, 0.0]))
    estimator = SimpleNamespace(grid=grid, map_version=0, velocity=(0.0, 0.0))
    nav = Navigator(ctx, estimator, object_radius=0.09)
    narrow = gap < 0.6
    assert CostMap(grid, safety_margin=nav.margin).connected(start, goal) is not narrow
    assert CostMap(grid, safety_margin=nav.narrow_margin).connected(start, goal)
    ok, why = nav.plan(goal, None)
    assert ok, why
    assert nav.path_margin == (nav.narrow_margin if narrow else nav.margin)
    crossing = nav.path[np.argmin(np.abs(nav.path[:, 1] - 3.0))]
    assert a < crossing[0] < b
    # A map update: the path is checked against the cost map of its own margin (with the
    # normal one the narrow gap would count as blocked).
    estimator.map_version = 1
    assert not nav.blocked()


def test_watcher_keeps_the_camera_coverage_that_explore_searches():
    # The tree wires the watcher's coverage grid (from the robot's own camera) into
    # Explore; an image marks the floor in front of the camera, not behind it.
    import math

    from taskprio.missions.exploration import Explore, WatchForObjects

    py_trees.blackboard.Blackboard.clear()
    sc = load_scenario(mission="I")
    robot = KinematicSim(sc.world)
    ctx = MissionContext(robot, sc, out=None)
    root = build_tree(ctx)
    root.setup_with_descendants()
    watcher = next(b for b in root.iterate() if isinstance(b, WatchForObjects))
    explore = next(b for b in root.iterate() if isinstance(b, Explore))
    assert explore.watcher is watcher and watcher.coverage is not None
    view = watcher.coverage.view
    assert view.max_range == sc.targets["detection_range"]
    cam = robot.camera_info()
    assert view.half_fov == pytest.approx(math.atan(cam.width / 2 / cam.K[0, 0]))
    for _ in range(20):
        robot.advance(ctx.dt)
        ctx.update_state()
    watcher.look()
    cov = watcher.coverage
    assert len(cov.poses) == 1 and cov.seen.sum() > 200
    x, y, th = ctx.base_pose
    grid = ctx.dead_reckoning.grid
    ahead = grid.world_to_cell(np.array([x + math.cos(th), y + math.sin(th)]))[0]
    behind = grid.world_to_cell(np.array([x - 0.5 * math.cos(th), y - 0.5 * math.sin(th)]))[0]
    assert cov.seen[ahead[0], ahead[1]] and not cov.seen[behind[0], behind[1]]
    assert 0.0 < explore.coverage_fraction() < 0.5  # of the floor known so far
