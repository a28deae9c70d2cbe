"""The behaviour trees of the report's missions (its figs. 4, 6 and 9)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np
import py_trees
from py_trees.behaviours import SetBlackboardVariable

from taskprio.navigation.footprint import Disc

from .behaviours import (
    AdjustEE,
    AtLocation,
    GetLocation,
    GoToLocation,
    ObstacleAvoidance,
    PickObject,
    PlaceObject,
    SendFlag,
    SetGoal,
    TurnArm,
    find_location,
)
from .context import Goal, MissionContext
from .navigate import DriveBase, approach_pose, configuration_base_pose, home_ee_offset
from .registry import MissionTrees, get_mission

__all__ = ["TREES", "build_tree"]

Seq = py_trees.composites.Sequence


def build_tree(ctx: MissionContext) -> py_trees.behaviour.Behaviour:
    """The root of the behaviour tree of ``ctx.scenario.name`` (its registry record's
    builder, see :mod:`~taskprio.missions.registry`).

    Raises:
        UnknownMissionError: (a ``ValueError``) no such mission; the known ones listed.
    """
    return get_mission(ctx.scenario.name).build_tree(ctx)


#: ``{mission name: tree builder}``, read live from the registry.
TREES: Mapping[str, Callable[[MissionContext], py_trees.behaviour.Behaviour]] = MissionTrees()


# ----------------------------------------------------------------------------- D*, D
def locations_tree(ctx: MissionContext) -> py_trees.behaviour.Behaviour:
    """Fig. 4: Adjust_EE, then for every location GetLocation and FindLocation."""
    locations = [tuple(loc) for loc in ctx.scenario.targets["locations"]]
    label = "D" if ctx.scenario.name == "D" else "D*"
    children: list[py_trees.behaviour.Behaviour] = [
        AdjustEE("Adjust_EE", ctx),
        SetBlackboardVariable("Set locations", "locations", locations, overwrite=True),
    ]
    bb = py_trees.blackboard.Client(name="locations tree")
    bb.register_key("goal", access=py_trees.common.Access.READ)
    distance = ctx.scenario.targets.get("approach_distance", 0.1)

    def base_goal() -> tuple[np.ndarray, float | None]:
        goal: Goal = bb.goal
        if goal.yaw is None:  # D*: position only; no heading needed
            return np.asarray(goal.position[:2]) - _home_reach(ctx, goal), None
        return configuration_base_pose(ctx, [*goal.position, goal.yaw], distance)

    for i in range(len(locations)):
        name = f"{label} location {i + 1}"
        children.append(Seq(name, memory=True, children=[
            GetLocation(f"GetLocation {i + 1}", ctx),
            py_trees.composites.Selector(f"FindLocation: GoToLocation {i + 1}", memory=True,
                                         children=[
                AtLocation(f"AtLocation: GoToLocation {i + 1}", ctx),
                Seq(f"Place base and go {i + 1}", memory=True, children=[
                    DriveBase(f"Place base {i + 1}", ctx, base_goal),
                    GoToLocation(f"GoToLocation {i + 1}", ctx),
                ]),
            ]),
        ]))
    return Seq(f"Task {label}", memory=True, children=children)


def _home_reach(ctx: MissionContext, goal: Goal) -> np.ndarray:
    """x-y from the base centre to a position goal with the arm at home, facing it."""
    d = np.asarray(goal.position[:2]) - ctx.base_pose[:2]
    n = float(np.hypot(*d))
    u = d / n if n > 1e-6 else np.array([1.0, 0.0])
    return u * float(np.hypot(*home_ee_offset(ctx)))


# ----------------------------------------------------------------------------- helpers
def _box(ctx: MissionContext):  # type: ignore[no-untyped-def]
    return ctx.scenario.world.box(ctx.scenario.targets["object"])


def _goal_at(label: str, point: Callable[[], np.ndarray],
             controller: str) -> Callable[[], Goal]:
    return lambda: Goal(tuple(point()), controller=controller, label=label)


def move(ctx: MissionContext, name: str, point: Callable[[], np.ndarray],
         controller: str = "arm") -> list[py_trees.behaviour.Behaviour]:
    """SetGoal + GoToLocation, the building block of the pick and place trees."""
    return [SetGoal(f"Set goal: {name}", ctx, _goal_at(name, point, controller)),
            GoToLocation(name, ctx)]


def pick_sequence(ctx: MissionContext, controller: str, known_top: np.ndarray,
                  lift_weighting: bool = False) -> list[py_trees.behaviour.Behaviour]:
    """Go to offset, move down, pick, move up (fig. 6)."""
    clearance = ctx.scenario.targets["clearance"]
    above = known_top - np.array([0.0, 0.0, clearance])
    steps = [
        *move(ctx, "Go To Offset", lambda: above, controller),
        *move(ctx, "Move Down to Pick", lambda: known_top, controller),
        PickObject("Pick_Object", ctx),
    ]
    lift = move(ctx, "Move Up with Object", lambda: above, controller)
    if lift_weighting:
        steps += [lift[0], SendFlag("SendFlag: weighting on", ctx, True), lift[1],
                  SendFlag("SendFlag: weighting off", ctx, False)]
    else:
        steps += lift
    return steps


def place_points(ctx: MissionContext, surface_z: float) -> tuple[float, float]:
    """Cup heights (world z) to hold the object ``place_clearance`` above a surface at
    ``surface_z``, and ``clearance`` higher."""
    box = _box(ctx)
    t = ctx.scenario.targets
    down = surface_z - box.size[2] - t["place_clearance"]
    return down, down - t["clearance"]


# ----------------------------------------------------------------------------- E, F
def task_e(ctx: MissionContext) -> py_trees.behaviour.Behaviour:
    """Fig. 6: pick an object with the arm alone."""
    top = _box(ctx).top_centre
    return Seq("Task E", memory=True, children=[
        AdjustEE("Adjust_EE", ctx), *pick_sequence(ctx, "arm", top)])


def platform_q1(ctx: MissionContext) -> float:
    """q1 that points the arm at the platform (q1 = -pi/2 is straight back)."""
    p = ctx.robot.params
    dx, dy = p.platform_x - p.arm_mount_x, p.platform_y
    # The arm frame is the base frame yawed by arm_mount_yaw.
    return math.atan2(dy, dx) - p.arm_mount_yaw


def platform_steps(ctx: MissionContext) -> list[py_trees.behaviour.Behaviour]:
    """Turn to the platform, lower the object on it, release, move up (fig. 7)."""
    p = ctx.robot.params
    down, up = place_points(ctx, -p.platform_height)

    def on_platform(z: float) -> Callable[[], np.ndarray]:
        return lambda: ctx.base_to_world([p.platform_x, p.platform_y, z])

    # Carry the object high enough to pass over the base and the platform.
    transfer = -p.platform_height - _box(ctx).size[2] - 0.07
    return [
        *move(ctx, "Lift for transfer",
              lambda: np.array([*ctx.ee_position()[:2], transfer]), "arm"),
        TurnArm("Turn to platform", ctx, platform_q1(ctx)),
        *move(ctx, "Above platform", on_platform(up), "arm"),
        *move(ctx, "Move down to platform", on_platform(down), "arm"),
        PlaceObject("Place_Object on platform", ctx),
        *move(ctx, "Move up from platform", on_platform(up), "arm"),
    ]


def task_f(ctx: MissionContext) -> py_trees.behaviour.Behaviour:
    """Fig. 9a: pick an object in front and place it on the robot's platform."""
    top = _box(ctx).top_centre
    return Seq("Task F", memory=True, children=[
        AdjustEE("Adjust_EE", ctx), *pick_sequence(ctx, "arm", top), *platform_steps(ctx)])


# ----------------------------------------------------------------------------- G
def drive_to_approach(ctx: MissionContext, name: str, target: Callable[[], np.ndarray],
                      exclude: tuple[str, ...] = ()) -> DriveBase:
    """Drive the base (turn, drive, turn, around known objects) to where it faces
    ``target()`` with the cup ``approach_distance`` short of it, from ``approach_side``."""
    t = ctx.scenario.targets

    def goal() -> tuple[np.ndarray, float]:
        base, heading, _ = approach_pose(ctx, target(), t["approach_distance"],
                                         t["approach_side"], exclude)
        return base, heading

    return DriveBase(name, ctx, goal, exclude=exclude)


def drive_home(ctx: MissionContext) -> DriveBase:
    """Drive the base back to its start pose around the known objects (placed ones too)."""
    start = ctx.scenario.world.start_pose
    return DriveBase("Drive back to start", ctx,
                     lambda: (np.array(start[:2]), float(start[2])))


def approach_point(ctx: MissionContext, target: np.ndarray, height: float) -> np.ndarray:
    """Cup point ``approach_distance`` short of ``target`` (x-y) on the line from the base,
    at ``height`` (world z)."""
    d = np.asarray(target[:2], dtype=float) - ctx.base_pose[:2]
    n = float(np.hypot(*d))
    u = d / n if n > 1e-6 else np.array([math.cos(ctx.base_pose[2]),
                                         math.sin(ctx.base_pose[2])])
    p = np.asarray(target[:2]) - u * ctx.scenario.targets["approach_distance"]
    return np.array([p[0], p[1], height])


def guard(ctx: MissionContext, name: str, centre: Callable[[], np.ndarray] | None
          ) -> ObstacleAvoidance:
    """The set-based obstacle task on the base around ``centre()`` (``None``: off)."""
    return ObstacleAvoidance(name, ctx, centre)


def transport_and_return(ctx: MissionContext) -> list[py_trees.behaviour.Behaviour]:
    """Drive to the place vicinity, place on the floor, move up, return to the start."""
    t = ctx.scenario.targets
    place = np.array(t["place"])
    down, up = place_points(ctx, 0.0)
    # The cup where Adjust_EE put it with the base at its start pose.
    w = ctx.scenario.world
    start_ee = ctx.whole.ee_position(np.array([*w.start_pose, *ctx.scenario.home_arm]))
    return [
        drive_to_approach(ctx, "Drive to place vicinity", lambda: place),
        *move(ctx, "Go to place vicinity", lambda: approach_point(ctx, place, up), "whole"),
        guard(ctx, "Obstacle avoidance on (place)", lambda: place),
        *move(ctx, "Move to place offset", lambda: np.array([*place, up]), "whole"),
        *move(ctx, "Move down to place", lambda: np.array([*place, down]), "whole"),
        PlaceObject("Place_Object", ctx),
        *move(ctx, "Move up from place", lambda: np.array([*place, up]), "whole"),
        guard(ctx, "Obstacle avoidance off (place)", None),
        AdjustEE("Arm home for driving", ctx),
        drive_home(ctx),
        *move(ctx, "Return to start", lambda: start_ee, "whole"),
    ]


def task_g(ctx: MissionContext) -> py_trees.behaviour.Behaviour:
    """Fig. 9b: pick, transport and place with dead reckoning and solution weighting.

    The base drives (around known objects) to face the object from the robot's side (or a
    free side), the whole robot picks with the obstacle task on the base around the object,
    lifts with solution weighting, drives to face the place, places, and drives back to the
    start around everything it knows of, the placed object included.
    """
    t = ctx.scenario.targets
    box = _box(ctx)
    known = np.array(t["known_object_position"])
    top = np.array([known[0], known[1], box.top_centre[2]])
    up = top[2] - t["clearance"]
    return Seq("Task G", memory=True, children=[
        AdjustEE("Adjust_EE", ctx),
        drive_to_approach(ctx, "Drive to pick vicinity", lambda: known),
        *move(ctx, "Go to pick vicinity", lambda: approach_point(ctx, known, up), "whole"),
        guard(ctx, "Obstacle avoidance on (object)", lambda: known),
        SetGoal("Set precise pick location", ctx,
                lambda: Goal(tuple(top - [0, 0, t["clearance"]]), label="above object")),
        find_location("Go To Offset", ctx),
        *move(ctx, "Move Down to Pick", lambda: top, "whole"),
        PickObject("Pick_Object", ctx),
        SetGoal("Set lift offset", ctx, lambda: Goal(tuple(top - [0, 0, t["clearance"]]))),
        SendFlag("SendFlag: weighting on", ctx, True),
        GoToLocation("Lift object", ctx),
        SendFlag("SendFlag: weighting off", ctx, False),
        guard(ctx, "Obstacle avoidance off (object)", None),
        *transport_and_return(ctx),
    ])




# ----------------------------------------------------------------------------- H
def task_h(ctx: MissionContext) -> py_trees.behaviour.Behaviour:
    """Fig. 9c: pick-transport-place with ArUco detection and obstacle avoidance.

    Near the approximate location: detect, go to the pick vicinity, detect again for
    precision, pick with the whole robot and the obstacle task on the base at the top,
    put the object on the platform, drive to the place location, take the object from
    the platform, place it (obstacle task around the place point), return to the start.
    """
    from .perception import ArUcoOffset, DetectArUco, SearchTurn

    t = ctx.scenario.targets
    box = _box(ctx)
    known = np.array(t["known_object_position"])
    ids = list(t["marker_ids"])
    clearance = t["clearance"]
    bb = py_trees.blackboard.Client(name="task H")
    bb.register_key("object_top", access=py_trees.common.Access.READ)

    def facing(target_xy: np.ndarray, distance: float, height: float) -> Callable[[], Goal]:
        """EE goal ``distance`` short of ``target_xy`` on the line from the robot, base
        facing the target."""
        def make() -> Goal:
            here = ctx.base_pose[:2]
            d = np.asarray(target_xy) - here
            n = float(np.linalg.norm(d))
            u = d / n if n > 1e-6 else np.array([1.0, 0.0])
            p = np.asarray(target_xy) - u * distance
            return Goal((p[0], p[1], height), heading=math.atan2(u[1], u[0]),
                        label="vicinity", tolerance=0.03)
        return make

    def detect(name: str) -> py_trees.behaviour.Behaviour:
        return py_trees.composites.Selector(f"Find marker: {name}", memory=False, children=[
            DetectArUco(f"Detect_ArUco: {name}", ctx, ids, t["marker_size"],
                        max_range=t["detection_range"]),
            SearchTurn(f"Search: {name}", ctx, t["search_turn_rate"], t["search_timeout_s"],
                       ids),
        ])

    def object_xy() -> np.ndarray:
        xy = np.asarray(bb.object_top)[:2]
        if box.name in ctx.known_objects:  # the detection replaces the prior
            ctx.known_objects[box.name] = Disc.around_box(xy[0], xy[1], box.size, box.name)
        return xy

    def obstacle_on(centre: Callable[[], np.ndarray], name: str) -> ObstacleAvoidance:
        return ObstacleAvoidance(name, ctx, centre)

    def obstacle_off(name: str) -> ObstacleAvoidance:
        return ObstacleAvoidance(name, ctx, None)

    view_height = -0.28
    place = np.array(t["place"])
    down, up = place_points(ctx, 0.0)
    p = ctx.robot.params
    _, plat_up = place_points(ctx, -p.platform_height)
    plat_top = -p.platform_height - box.size[2]
    w = ctx.scenario.world
    home_ee = ctx.whole.ee_position(np.array([*w.start_pose, *ctx.scenario.home_arm]))

    def on_platform(z: float) -> Callable[[], np.ndarray]:
        return lambda: ctx.base_to_world([p.platform_x, p.platform_y, z])

    transfer = -p.platform_height - box.size[2] - 0.07
    front_q1 = float(ctx.scenario.home_arm[0])
    return Seq("Task H", memory=True, children=[
        AdjustEE("Adjust_EE", ctx),
        DriveBase("Drive near approximate location", ctx,
                  lambda: approach_pose(ctx, known, 1.0, t["approach_side"])[:2]),
        SetGoal("Set approximate location", ctx, facing(known, 1.0, view_height)),
        GoToLocation("Go near approximate location", ctx),
        AdjustEE("Arm out of camera view", ctx),
        detect("approximate"),
        ArUcoOffset("ArUco_Offset", ctx, box.size, clearance),
        SetGoal("Set pick vicinity", ctx, lambda: facing(object_xy(), 0.6, view_height)()),
        GoToLocation("Go to pick vicinity", ctx),
        AdjustEE("Arm out of camera view (2)", ctx),
        detect("precise"),
        ArUcoOffset("ArUco_Offset (precise)", ctx, box.size, clearance),
        obstacle_on(object_xy, "Obstacle avoidance on (object)"),
        SetGoal("Set pick offset", ctx,
                lambda: Goal(tuple(np.asarray(bb.object_top) - [0, 0, clearance]))),
        GoToLocation("Go To Offset", ctx),
        SetGoal("Set pick location", ctx, lambda: Goal(tuple(np.asarray(bb.object_top)))),
        GoToLocation("Move Down to Pick", ctx),
        PickObject("Pick_Object", ctx),
        SetGoal("Set lift offset", ctx,
                lambda: Goal(tuple(np.asarray(bb.object_top) - [0, 0, clearance]))),
        GoToLocation("Move Up with Object", ctx),
        obstacle_off("Obstacle avoidance off"),
        *platform_steps(ctx),
        AdjustEE("Arm home for driving", ctx),
        drive_to_approach(ctx, "Drive to place vicinity", lambda: place),
        SetGoal("Set place vicinity", ctx, facing(place, t["approach_distance"], view_height)),
        GoToLocation("Go to place vicinity", ctx),
        TurnArm("Turn to platform (retrieve)", ctx, platform_q1(ctx)),
        *move(ctx, "Above object on platform", on_platform(plat_up + 0.0), "arm"),
        *move(ctx, "Down to object on platform", on_platform(plat_top), "arm"),
        PickObject("Pick_Object from platform", ctx),
        *move(ctx, "Lift from platform", on_platform(transfer), "arm"),
        TurnArm("Turn to front", ctx, front_q1),
        obstacle_on(lambda: place, "Obstacle avoidance on (place)"),
        *move(ctx, "Move to place offset", lambda: np.array([*place, up]), "whole"),
        *move(ctx, "Move down to place", lambda: np.array([*place, down]), "whole"),
        PlaceObject("Place_Object", ctx),
        *move(ctx, "Move up from place", lambda: np.array([*place, up]), "whole"),
        obstacle_off("Obstacle avoidance off (place)"),
        # Around everything it knows of, the object it just placed included.
        AdjustEE("Arm home for the drive back", ctx),
        drive_home(ctx),
        *move(ctx, "Return to start", lambda: home_ee, "whole"),
    ])

