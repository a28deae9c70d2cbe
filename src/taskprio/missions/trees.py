"""The behaviour trees of the report's missions D*, D, E, F, G and H (its figs. 4, 6 and 9).

Each tree is built from the named subtrees of :mod:`~taskprio.missions.subtrees` and the
scoped switches of :mod:`~taskprio.missions.switches`; each mission's record in
:mod:`~taskprio.missions.registry` names its builder here.
"""

from __future__ import annotations

import numpy as np
import py_trees
from py_trees.behaviours import SetBlackboardVariable

from taskprio.navigation.footprint import Disc

from .behaviours import AdjustEE, AtLocation, GetLocation, GoToLocation
from .context import Goal, MissionContext
from .navigate import DriveBase, configuration_base_pose, home_ee_offset
from .registry import get_mission
from .subtrees import (
    approach_point,
    carry_and_place,
    drive_home,
    drive_to_approach,
    facing_goal,
    floor_heights,
    go_to_vicinity,
    goal_at,
    locate_object,
    move,
    move_to_goal,
    pick,
    place_on_floor,
    platform_heights,
    platform_q1,
    put_on_platform,
    return_to_start,
)

__all__ = ["build_tree", "locations_tree", "task_e", "task_f", "task_g", "task_h"]

# Names older code imports from here (the subtrees now live in .subtrees).
__all__ += ["approach_point", "drive_home", "drive_to_approach", "move", "pick_sequence",
            "place_points", "platform_q1", "platform_steps"]

Seq = py_trees.composites.Sequence


def build_tree(ctx: MissionContext) -> py_trees.behaviour.Behaviour:
    """The root of the behaviour tree of ``ctx.scenario.name`` (its registry record's
    builder, see :mod:`~taskprio.missions.registry`).

    Raises:
        UnknownMissionError: (a ``ValueError``) no such mission; the known ones listed.
    """
    return get_mission(ctx.scenario.name).build_tree(ctx)


# ----------------------------------------------------------------------------- D*, D
def locations_tree(ctx: MissionContext) -> py_trees.behaviour.Behaviour:
    """Fig. 4: Adjust_EE, then for every location GetLocation and FindLocation."""
    locations = [tuple(loc) for loc in ctx.scenario.targets["locations"]]
    label = ctx.scenario.name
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


def place_points(ctx: MissionContext, surface_z: float) -> tuple[float, float]:
    """Cup heights (world z) to hold ``targets.object`` ``place_clearance`` above a
    surface at ``surface_z``, and ``clearance`` higher."""
    t = ctx.scenario.targets
    return floor_heights(_box(ctx).size[2], t["clearance"], t["place_clearance"], surface_z)


def pick_sequence(ctx: MissionContext, controller: str, known_top: np.ndarray,
                  lift_weighting: bool = False) -> list[py_trees.behaviour.Behaviour]:
    """Go to offset, move down, pick, move up (fig. 6): :func:`subtrees.pick
    <taskprio.missions.subtrees.pick.pick>` at a fixed top centre."""
    top = np.asarray(known_top, dtype=float)
    return pick(ctx, lambda: top, controller, lift_weighting=lift_weighting)


def platform_steps(ctx: MissionContext) -> list[py_trees.behaviour.Behaviour]:
    """Turn to the platform, lower the object on it, release, move up (fig. 7)."""
    return put_on_platform(ctx, platform_heights(ctx))


# ----------------------------------------------------------------------------- E, F
def task_e(ctx: MissionContext) -> py_trees.behaviour.Behaviour:
    """Fig. 6: pick an object with the arm alone."""
    top = _box(ctx).top_centre
    return Seq("Task E", memory=True, children=[
        AdjustEE("Adjust_EE", ctx), *pick(ctx, lambda: top, "arm")])


def task_f(ctx: MissionContext) -> py_trees.behaviour.Behaviour:
    """Fig. 9a: pick an object in front and place it on the robot's platform."""
    top = _box(ctx).top_centre
    return Seq("Task F", memory=True, children=[
        AdjustEE("Adjust_EE", ctx), *pick(ctx, lambda: top, "arm"),
        *put_on_platform(ctx, platform_heights(ctx))])


# ----------------------------------------------------------------------------- G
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
    place = np.array(t["place"])
    floor = place_points(ctx, 0.0)
    return Seq("Task G", memory=True, children=[
        AdjustEE("Adjust_EE", ctx),
        *go_to_vicinity(ctx, "Drive to pick vicinity", "Go to pick vicinity", lambda: known,
                        goal_at("Go to pick vicinity",
                                lambda: approach_point(ctx, known, up), "whole")),
        *pick(ctx, lambda: top, "whole", obstacle=lambda: known, lift_weighting=True,
              skip_offset_if_there=True, lift_name="Lift object"),
        *go_to_vicinity(ctx, "Drive to place vicinity", "Go to place vicinity", lambda: place,
                        goal_at("Go to place vicinity",
                                lambda: approach_point(ctx, place, floor[1]), "whole")),
        *place_on_floor(ctx, lambda: place, floor),
        *return_to_start(ctx, "Arm home for driving"),
    ])


# ----------------------------------------------------------------------------- H
def task_h(ctx: MissionContext) -> py_trees.behaviour.Behaviour:
    """Fig. 9c: pick-transport-place with ArUco detection and obstacle avoidance.

    Near the approximate location: detect, go to the pick vicinity, detect again for
    precision, pick with the whole robot and the obstacle task on the base at the top,
    put the object on the platform, drive to the place location, take the object from
    the platform, place it (obstacle task around the place point), return to the start.
    """
    t = ctx.scenario.targets
    box = _box(ctx)
    known = np.array(t["known_object_position"])
    bb = py_trees.blackboard.Client(name="task H")
    bb.register_key("object_top", access=py_trees.common.Access.READ)

    def object_top() -> np.ndarray:
        return np.asarray(bb.object_top)

    def object_xy() -> np.ndarray:
        xy = object_top()[:2]
        if box.name in ctx.known_objects:  # the detection replaces the prior
            ctx.known_objects[box.name] = Disc.around_box(xy[0], xy[1], box.size, box.name)
        return xy

    view_height = -0.28
    place = np.array(t["place"])
    platform = platform_heights(ctx)
    return Seq("Task H", memory=True, children=[
        AdjustEE("Adjust_EE", ctx),
        *go_to_vicinity(ctx, "Drive near approximate location", "Go near approximate location",
                        lambda: known, facing_goal(ctx, lambda: known, 1.0, view_height),
                        distance=1.0),
        *locate_object(ctx, "approximate", "Arm out of camera view", "ArUco_Offset"),
        *move_to_goal(ctx, "Go to pick vicinity",
                      facing_goal(ctx, object_xy, 0.6, view_height)),
        *locate_object(ctx, "precise", "Arm out of camera view (2)", "ArUco_Offset (precise)"),
        *pick(ctx, object_top, "whole", obstacle=object_xy),
        *carry_and_place(ctx, platform, lambda: place, place_points(ctx, 0.0), go_to_vicinity(
            ctx, "Drive to place vicinity", "Go to place vicinity", lambda: place,
            facing_goal(ctx, lambda: place, t["approach_distance"], view_height))),
        # Around everything it knows of, the object it just placed included.
        *return_to_start(ctx, "Arm home for the drive back"),
    ])
