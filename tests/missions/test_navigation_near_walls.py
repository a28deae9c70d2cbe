"""Mission I's navigation near walls: the margin ladder of a planner query, a wall-aware
approach pose in a dead-end corridor, the DWA's hard margin and the boxed-in recovery
(back out the way it came), on hand-made worlds driven in the kinematic simulator."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from py_trees.common import Status

from taskprio.interface import NotAvailableError
from taskprio.missions.integration_metrics import footprint_wall_clearance
from taskprio.missions.navigator import Navigator
from taskprio.navigation.costmap import CostMap
from taskprio.navigation.dwa import DwaStatus
from taskprio.navigation.footprint import Footprint
from taskprio.navigation.scan_matching import scan_points, transform_points
from taskprio.robots import TurtlebotSwiftPro
from taskprio.robots.params import TURTLEBOT
from taskprio.sim.kinematic import KinematicSim
from taskprio.sim.world import Wall, World
from tests.navigation.rooms import true_grid, wall_distance

HOME_ARM = (1.3, -0.5, -0.4, 0.0)
FP = Footprint(TURTLEBOT)


def footprint_clearance(world: World, pose: np.ndarray) -> float:
    """True distance of the footprint (body and platform) to the walls, m: the metric of
    the summary's ``min_wall_clearance_m``."""
    return float(footprint_wall_clearance(world, np.asarray(pose)[None, :3], TURTLEBOT)[0])


def _no_camera() -> None:
    raise NotAvailableError("this test robot has no camera")


class SimContext:
    """The slice of a mission context the navigator uses, over a kinematic simulator with
    a perfect pose and a known map."""

    dt = 0.05

    def __init__(self, world: World, pose: tuple[float, float, float]) -> None:
        import dataclasses

        self.world = world
        self.sim = KinematicSim(dataclasses.replace(world, start_pose=pose, lidar_noise=0.0))
        self.robot = SimpleNamespace(params=TURTLEBOT, object_held=False,
                                     camera_info=_no_camera, depth_image=_no_camera)
        self.settings = SimpleNamespace(max_velocity=[0.3, 0.6, 1.0, 1.0, 1.0, 1.0])
        self.scenario = SimpleNamespace(home_arm=HOME_ARM)
        self.whole = TurtlebotSwiftPro()
        self.time = 0.0
        self.events: list[str] = []
        self.min_clearance = math.inf

    @property
    def base_pose(self) -> np.ndarray:
        return self.sim.ground_truth_pose()

    def command_whole(self, v: np.ndarray) -> None:
        self.sim.command_base_velocity(float(v[0]), float(v[1]))

    def halt(self) -> None:
        self.sim.command_base_velocity(0.0, 0.0)

    def say(self, text: str) -> None:
        self.events.append(text)

    def fail(self, reason: str) -> None:
        self.events.append(f"FAILURE: {reason}")

    def step(self) -> None:
        self.sim.advance(self.dt)
        self.time += self.dt
        self.min_clearance = min(self.min_clearance,
                                 footprint_clearance(self.world, self.base_pose))

    def scan_obstacles(self) -> np.ndarray:
        pts = scan_points(self.sim.lidar_scan(), (TURTLEBOT.lidar_x, 0.0, 0.0), max_range=3.0)
        return transform_points(self.base_pose, pts)


def navigator(world: World, pose: tuple[float, float, float]) -> tuple[Navigator, SimContext]:
    ctx = SimContext(world, pose)
    estimator = SimpleNamespace(grid=true_grid(world), map_version=0, velocity=(0.0, 0.0),
                                scan_obstacles=ctx.scan_obstacles)
    return Navigator(ctx, estimator, object_radius=0.09), ctx  # type: ignore[arg-type]


def drive(nav: Navigator, ctx: SimContext, ticks: int) -> DwaStatus:
    """Tick the navigator's DWA until it stops moving (or ``ticks`` ticks); its status."""
    status = DwaStatus.MOVING
    for _ in range(ticks):
        status = nav.drive()
        if status is not DwaStatus.MOVING:
            break
        ctx.step()
    return status


def room_with(*inner: Wall) -> World:
    return World(walls=(Wall((0, 0), (6, 0)), Wall((6, 0), (6, 6)), Wall((6, 6), (0, 6)),
                        Wall((0, 6), (0, 0)), *inner))


# A dead-end corridor 0.9 m wide along the west wall: x in [0, 0.9], open at y = 1,
# closed at y = 6 by the outer wall.
CORRIDOR = room_with(Wall((0.9, 1.0), (0.9, 6.0)))


@pytest.mark.parametrize(("gap", "narrow"), [(1.0, False), (0.62, True), (0.58, True)])
def test_a_planner_query_relaxes_the_margin_step_by_step(gap, narrow):
    # A wall across the room at y = 3 with one gap: the path keeps the first (largest)
    # margin of the ladder that leaves a way through it (1 m: the comfortable 10 cm; 0.58
    # to 0.62 m: only the hard minimum, the base being 0.354 m wide), and the DWA's
    # margins follow the path's.
    a, b = 3.0 - gap / 2, 3.0 + gap / 2
    world = room_with(Wall((0, 3), (a, 3)), Wall((b, 3), (6, 3)))
    nav, _ = navigator(world, (1.5, 1.5, 0.0))
    grid = nav.estimator.grid
    start, goal = np.array([1.5, 1.5]), np.array([1.5, 4.5])
    assert nav.margins[0] > nav.margins[-1] and list(nav.margins) == sorted(nav.margins)[::-1]
    fits = [m for m in nav.margins if CostMap(grid, safety_margin=m).connected(start, goal)]
    assert fits and (fits[0] == nav.narrow_margin) is narrow
    ok, why = nav.plan(goal, None)
    assert ok, why
    margin = fits[0]
    assert nav.path_margin == margin
    crossing = nav.path[np.argmin(np.abs(nav.path[:, 1] - 3.0))]
    assert a < crossing[0] < b
    cfg = nav.dwa.config
    assert nav.hard_margin <= cfg.safety_margin < cfg.comfort_margin <= max(margin, 0.04)
    if margin == nav.narrow_margin:
        assert cfg.safety_margin == nav.hard_margin
    else:
        assert cfg.safety_margin == nav.normal_config.safety_margin
    # Stuck: relaxed to the hard margin, back to the path's margins for the next goal.
    nav.tight(True)
    assert nav.dwa.config.safety_margin == nav.hard_margin
    nav.tight(False)
    assert nav.dwa.config == cfg
    # A map update: the path is checked against the cost map of its own margin.
    nav.estimator.map_version = 1
    assert not nav.blocked()


def test_the_dwa_never_comes_closer_than_the_hard_margin_through_a_narrow_gap():
    world = room_with(Wall((0, 3), (2.71, 3)), Wall((3.29, 3), (6, 3)))  # a 0.58 m gap
    nav, ctx = navigator(world, (3.0, 1.5, math.pi / 2))
    ok, why = nav.plan(np.array([3.0, 4.5]), None)
    assert ok, why
    status = drive(nav, ctx, 1600)
    assert status is DwaStatus.GOAL_REACHED, nav.last_message
    assert ctx.min_clearance >= nav.hard_margin - 0.01


def test_a_gap_only_the_hard_margin_leaves_is_planned_at_it_as_the_last_resort():
    # A 0.56 m gap (the base is 0.354 m wide) that no margin of a ladder ending at 8 cm
    # leaves on the 5 cm cells; the DWA's own hard margin (3 cm) does, and the base keeps
    # it from the scan through the gap. (With the default ladder a box 0.45 m from a wall
    # closed the only way to the rest of a sweep layout at 5 cm: "objects never found".)
    world = room_with(Wall((0, 3), (2.72, 3)), Wall((3.28, 3), (6, 3)))
    nav, ctx = navigator(world, (3.0, 1.5, math.pi / 2))
    nav.margins = (0.10, 0.08)
    grid = nav.estimator.grid
    start, goal = np.array([3.0, 1.5]), np.array([3.0, 4.5])
    assert not any(CostMap(grid, safety_margin=m).connected(start, goal) for m in nav.margins)
    ok, why = nav.plan(goal, None)
    assert ok, why
    assert nav.path_margin == nav.hard_margin
    assert nav.dwa.config.safety_margin == nav.hard_margin
    status = drive(nav, ctx, 1600)
    assert status is DwaStatus.GOAL_REACHED, nav.last_message
    assert ctx.min_clearance >= nav.hard_margin - 0.01


def test_a_spot_where_the_base_could_not_turn_is_not_chosen_again():
    nav, _ = navigator(room_with(), (3.0, 1.0, math.pi / 2))
    target = np.array([3.0, 3.0])
    first, _, _ = nav.standoff(target, 0.6)
    nav.avoid.append(first)
    second, _, final = nav.standoff(target, 0.6)
    assert final and np.linalg.norm(second - first) > 0.2
    assert np.linalg.norm(second - target) == pytest.approx(0.6, abs=1e-6)


def test_the_approach_pose_leaves_room_to_turn_in_a_dead_end_corridor():
    # A place location 0.2 m from the corridor's side wall: straight from the robot (below
    # it) the whole-robot motion would leave the base with its side 0.2 m from the wall,
    # too close to turn in place. The approach pose has room to turn there and after.
    nav, ctx = navigator(CORRIDOR, (0.45, 0.6, math.pi / 2))
    target = np.array([0.2, 3.0])
    reach = 0.33
    base, heading, final = nav.standoff(target, 0.5)
    assert final
    u = np.array([math.cos(heading), math.sin(heading)])
    assert np.allclose(base + np.linalg.norm(target - base) * u, target, atol=1e-6)
    end = target - reach * u
    room = FP.turn_radius + nav.hard_margin
    for xy in (base, end):
        assert wall_distance(CORRIDOR, xy[None])[0] >= room
    # The straight approach would have had no room.
    assert wall_distance(CORRIDOR, (target - [0.0, reach])[None])[0] < room
    # And the base gets there and turns to face the target.
    ok, why = nav.plan(base, heading)
    assert ok, why
    status = drive(nav, ctx, 1600)
    assert status is DwaStatus.GOAL_REACHED, nav.last_message
    assert ctx.min_clearance > 0.0



def test_the_room_to_turn_after_a_pick_leaves_the_picked_object_out():
    # A 0.62 m corridor (y in [2, 3]) into the north half of the room, a box 0.55 m beyond
    # its mouth, the robot below. Straight from the robot the base would stand in the
    # corridor, too narrow to turn in. Where the whole-robot motion leaves it (the cup's
    # reach, 0.33 m, from the box) the box is on the platform: its own disc must not count
    # against the room there, or no side ever had room and the pose in the corridor was
    # taken (the turn-room check was dead for every pick).
    world = room_with(Wall((0, 3), (2.69, 3)), Wall((3.31, 3), (6, 3)),
                      Wall((2.69, 2), (2.69, 3)), Wall((3.31, 2), (3.31, 3)))
    nav, _ = navigator(world, (3.0, 1.2, math.pi / 2))
    box = np.array([3.0, 3.55])
    nav.set_object("object 1", box)
    base, heading, final = nav.standoff(box, 0.6)
    assert final
    u = np.array([math.cos(heading), math.sin(heading)])
    room = FP.turn_radius + nav.hard_margin
    assert base[1] > 3.1  # not in the corridor
    for xy in (base, box - 0.33 * u):
        assert wall_distance(world, xy[None])[0] >= room
    # The box itself still counts where the base stands (and is not left out of the map).
    assert np.linalg.norm(base - box) >= 0.6 - 1e-9
    assert nav.costmap().clearance(box)[0] == 0.0


def test_a_far_approach_pose_is_a_step_until_the_base_is_there():
    # The map does not know the target's surroundings within 0.8 m yet: the nearest spot
    # with a clear line lies 1.2 m off. From afar that is a step (the lidar fills in the
    # rest on the way, a nearer spot may do); asked again from there, it is final.
    world = room_with()
    target = np.array([3.0, 4.0])
    nav, _ = navigator(world, (3.0, 1.0, math.pi / 2))
    grid = nav.estimator.grid
    centres = grid.cell_to_world(np.argwhere(np.ones(grid.shape, bool))).reshape(
        (*grid.shape, 2))
    grid.log_odds[np.linalg.norm(centres - target, axis=-1) < 0.8] = 0.0  # unknown
    base, heading, final = nav.standoff(target, 0.6)
    assert not final and np.linalg.norm(base - target) > 0.85
    there, _ = navigator(world, (*base, heading))
    there.estimator.grid.log_odds[:] = grid.log_odds
    again, _, final = there.standoff(target, 0.6)
    assert final and np.allclose(again, base)

DEAD_END = (Wall((2.71, 1.6), (2.71, 2.6)), Wall((3.29, 1.6), (3.29, 2.6)),
            Wall((2.71, 2.6), (3.29, 2.6)))


@pytest.mark.parametrize("hard_margin", [0.05, None])
def test_boxed_in_at_a_dead_end_the_base_backs_out_the_way_it_came(hard_margin):
    # A dead-end corridor 0.58 m wide and 1 m long; the base drove in to 0.2 m of its end,
    # and the next goal is behind it. The platform sweeps 0.25 m round: with a hard margin
    # of 5 cm there is no room to turn (0.25 + 0.05 on either side > 0.29), the DWA
    # (forwards only) is stuck, and the recovery backs out along the trail into the room,
    # where the base turns and reaches the goal. At the default hard margin (3 cm) the DWA
    # turns round on short arcs in the corridor instead (once no progress lets the comfort
    # margin give way).
    # Either way never closer than the hard margin.
    nav, ctx = navigator(room_with(*DEAD_END), (3.0, 1.1, math.pi / 2))
    if hard_margin is not None:
        nav.hard_margin = hard_margin
    ok, why = nav.plan(np.array([3.0, 2.15]), math.pi / 2)  # drive in
    assert ok, why
    status = drive(nav, ctx, 1600)
    assert status is DwaStatus.GOAL_REACHED, nav.last_message
    assert nav.boxed_in(ctx.base_pose, ctx.scan_obstacles())  # no room to turn in place
    ok, why = nav.plan(np.array([2.0, 1.1]), None)  # the next goal, behind the base
    assert ok, why
    status = drive(nav, ctx, 3000)
    backed = any("backing out" in e for e in ctx.events)
    assert backed is (hard_margin is not None), ctx.events
    assert status is DwaStatus.GOAL_REACHED, (nav.last_message, ctx.events)
    assert ctx.min_clearance >= nav.hard_margin - 0.01


def test_boxed_in_without_a_way_back_the_stuck_stands():
    # Boxed in on every side (a closed cell just larger than the footprint): no trail to
    # reverse along that is clear, so the DWA's stuck is reported, and nothing is hit.
    world = World(walls=(Wall((2.7, 2.6), (3.3, 2.6)), Wall((3.3, 2.6), (3.3, 3.3)),
                         Wall((3.3, 3.3), (2.7, 3.3)), Wall((2.7, 3.3), (2.7, 2.6)),
                         *room_with().walls))
    nav, ctx = navigator(world, (3.0, 3.05, math.pi / 2))
    nav.trail = []
    nav.path = np.array([[3.0, 3.05], [3.0, 2.0], [1.0, 1.0]])
    nav.dwa.set_path(nav.path)
    status = drive(nav, ctx, 1000)
    assert status is DwaStatus.STUCK
    assert ctx.min_clearance > 0.0


def test_the_guard_stops_the_base_of_a_whole_robot_motion_short_of_a_wall():
    # Facing a wall (the body 4 cm from it): a whole-robot command driving on towards it
    # keeps only the arm's rates; one backing away, or with the wall far, passes as it is.
    world = room_with()
    x = 6.0 - TURTLEBOT.body_radius - 0.04
    nav, ctx = navigator(world, (x, 3.0, 0.0))
    zeta = np.array([0.2, 0.1, 0.3, -0.2, 0.1, 0.0])
    guarded = nav.guard(zeta)
    np.testing.assert_array_equal(guarded[:2], 0.0)
    np.testing.assert_array_equal(guarded[2:], zeta[2:])
    assert any("base stopped short" in e for e in ctx.events)
    away = np.array([-0.2, 0.0, 0.3, -0.2, 0.1, 0.0])
    np.testing.assert_array_equal(nav.guard(away), away)
    # Driven by the guarded command at every tick, the footprint never reaches the wall.
    for _ in range(60):
        ctx.command_whole(nav.guard(zeta))
        ctx.step()
    assert ctx.min_clearance > 0.01
    free, _ = navigator(world, (3.0, 3.0, 0.0))
    np.testing.assert_array_equal(free.guard(zeta), zeta)


def test_a_step_towards_a_target_takes_any_heading():
    # A step towards a target whose surroundings the map does not know yet ends where the
    # lidar can see more (``final`` False): its heading does not matter. Here the step
    # lies in the 0.58 m dead end, where the base cannot turn to face west; asked to, it
    # was boxed in, backed out and went back to the same spot until its replans ran out.
    from taskprio.missions.navigate_to import NavigateTo

    nav, ctx = navigator(room_with(*DEAD_END), (3.0, 1.1, math.pi / 2))
    nav.hard_margin = 0.05  # no room to turn in the corridor (see the test above)
    goals = [(np.array([3.0, 2.15]), math.pi, False), (np.array([2.0, 1.1]), None, True)]
    asked: list[tuple[np.ndarray, float | None, bool]] = []

    def target() -> tuple[np.ndarray, float | None, bool]:
        asked.append(goals[min(len(asked), 1)])
        return asked[-1]

    go = NavigateTo("Go", ctx, nav, target)  # type: ignore[arg-type]
    go.initialise()
    status = None
    for _ in range(4000):
        status = go.update()
        if status is not Status.RUNNING:
            break
        ctx.step()
    assert status is Status.SUCCESS, ctx.events[-1:]
    assert len(asked) == 2 and np.linalg.norm(ctx.base_pose[:2] - (2.0, 1.1)) < 0.1
    assert not any("cannot turn" in e for e in ctx.events), ctx.events
    assert ctx.min_clearance >= nav.hard_margin - 0.01
