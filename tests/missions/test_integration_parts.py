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


def _default_tree() -> tuple[KinematicSim, MissionContext, py_trees.behaviour.Behaviour]:
    """The default mission I tree over a kinematic simulator, set up (a fresh blackboard)."""
    py_trees.blackboard.Blackboard.clear()
    sc = load_scenario(mission="I")
    robot = KinematicSim(sc.world)
    ctx = MissionContext(robot, sc, out=None)
    root = build_tree(ctx)
    root.setup_with_descendants()
    return robot, ctx, root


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


def test_watcher_keeps_the_camera_coverage_that_explore_searches():
    # The tree wires the watcher's coverage grid (from the robot's own camera) into
    # Explore; an image marks the floor in front of the camera, not behind it.
    import math

    from taskprio.missions.exploration import Explore, WatchForObjects

    robot, ctx, root = _default_tree()
    watcher = next(b for b in root.iterate() if isinstance(b, WatchForObjects))
    explore = next(b for b in root.iterate() if isinstance(b, Explore))
    assert explore.watcher is watcher and watcher.coverage is not None
    view = watcher.coverage.view
    assert view.max_range == ctx.scenario.targets["detection_range"]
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


def test_relocalises_at_the_place_vicinity_and_again_right_before_moving_down():
    from taskprio.missions.integration import Relocalise

    py_trees.blackboard.Blackboard.clear()
    sc = load_scenario(mission="I")
    ctx = MissionContext(KinematicSim(sc.world), sc, out=None)
    nodes = list(build_tree(ctx).iterate())
    names = [n.name for n in nodes]
    at = {n: names.index(n) for n in ("Go to place vicinity", "Re-localise against the map",
                                      "Move to place offset", "Re-localise before moving down",
                                      "Move down to place", "Place_Object")}
    assert (at["Go to place vicinity"] < at["Re-localise against the map"]
            < at["Move to place offset"] < at["Re-localise before moving down"]
            < at["Move down to place"] < at["Place_Object"])
    last = nodes[at["Re-localise before moving down"]]
    assert isinstance(last, Relocalise) and last.summary_key == "relocalised_before_down_m"


def test_relocalise_standing_still_is_bounded_and_reported():
    # Out 1 m, turn round on the spot, back to the start with biased wheels; standing
    # there, re-localising matches the first keyframes, moves the pose by less than the
    # largest accepted correction and leaves it within a centimetre of the truth.
    import math

    py_trees.blackboard.Blackboard.clear()
    sc = load_scenario(mission="I")
    robot = KinematicSim(sc.world)
    ctx = MissionContext(robot, sc, out=None)
    build_tree(ctx)
    est = ctx.dead_reckoning

    def drive(v: float, w: float, seconds: float) -> None:
        for _ in range(round(seconds / ctx.dt)):
            robot.command_base_velocity(v, w)
            robot.advance(ctx.dt)
            ctx.update_state()

    drive(0.2, 0.0, 5.0)
    drive(0.0, 0.5, math.pi / 0.5)
    drive(0.2, 0.0, 5.0)
    drive(0.0, 0.0, 0.2)
    accepted, moved = est.relocalise()
    after = float(np.linalg.norm(est.pose[:2] - robot.ground_truth_pose()[:2]))
    assert accepted >= 1 and 0.0 <= moved <= 0.15
    assert after < 0.01


def test_explore_keeps_the_search_round_the_robot_after_three_drops_in_place():
    # Viewpoints beyond a gap only the narrow margin passes: after three dropped in a row
    # with the base still where the first was dropped, the search keeps to the normal
    # margin's region round the robot (the way out failed each time); a visited viewpoint
    # or the base getting away starts the count again.
    from taskprio.missions.exploration import Explore
    from taskprio.navigation import Viewpoint

    robot, ctx, root = _default_tree()
    explore = next(b for b in root.iterate() if isinstance(b, Explore))
    for _ in range(150):  # a turn in place: a map and images round the start
        robot.command_base_velocity(0.0, 0.8)
        robot.advance(ctx.dt)
        ctx.update_state()
        explore.watcher.look()
    robot.command_base_velocity(0.0, 0.0)
    explore.search = explore._new_search()
    assert len(explore.search.candidates)

    def drop() -> None:
        explore.kind = "viewpoint"
        explore.viewpoint = Viewpoint(ctx.base_pose[:2] + 1.0, 0.0, 1.0, 10, True)
        explore.goal = explore.viewpoint.xy
        explore._drop_goal("stuck: test")

    drop()
    drop()
    assert not explore._region_only
    explore._confined = (ctx.base_pose[:2] + 2.0, 2)  # the base got away since
    drop()
    assert not explore._region_only and explore._confined[1] == 1
    drop()
    drop()
    assert explore._region_only
    nav = explore.nav
    region = nav.costmap(margin=nav.margin).region(ctx.base_pose[:2], snap_radius=0.5)
    cells = nav.costmap().cells(explore.search.candidates)
    assert region[cells[:, 0], cells[:, 1]].all()
