"""Subtree: one motion of the cup to a goal (the building block of every other subtree).

``SetGoal`` writes the goal (computed when the motion starts, so it may depend on the
state or a detection) and ``GoToLocation`` runs the task-priority controller to it.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import py_trees

from ..behaviours import GoToLocation, SetGoal, find_location
from ..context import Goal, MissionContext

__all__ = ["approach_point", "facing_goal", "goal_at", "move", "move_to_goal"]

Point = Callable[[], np.ndarray]


def goal_at(label: str, point: Point, controller: str) -> Callable[[], Goal]:
    """A goal maker: the cup to ``point()`` (world NED, m), position only."""
    return lambda: Goal(tuple(point()), controller=controller, label=label)


def move(ctx: MissionContext, name: str, point: Point,
         controller: str = "arm") -> list[py_trees.behaviour.Behaviour]:
    """SetGoal + GoToLocation ``name``: the cup to ``point()`` with the ``"arm"``-alone or
    the ``"whole"``-robot controller."""
    return [SetGoal(f"Set goal: {name}", ctx, goal_at(name, point, controller)),
            GoToLocation(name, ctx)]


def move_to_goal(ctx: MissionContext, name: str, make_goal: Callable[[], Goal],
                 skip_if_there: bool = False) -> list[py_trees.behaviour.Behaviour]:
    """SetGoal + GoToLocation ``name`` to ``make_goal()``; with ``skip_if_there`` the
    report's FindLocation selector (AtLocation, else GoToLocation)."""
    go = find_location(name, ctx) if skip_if_there else GoToLocation(name, ctx)
    return [SetGoal(f"Set goal: {name}", ctx, make_goal), go]


def facing_goal(ctx: MissionContext, target_xy: Callable[[], np.ndarray], distance: float,
                height: float, tolerance: float = 0.03) -> Callable[[], Goal]:
    """A goal maker: the cup ``distance`` short of ``target_xy()`` on the line from the
    robot, at ``height`` (world z), with the base facing the target (a lower-priority
    heading task) and ``tolerance`` (m) to count as there."""
    def make() -> Goal:
        target = np.asarray(target_xy(), dtype=float)[:2]
        d = target - ctx.base_pose[:2]
        n = float(np.linalg.norm(d))
        u = d / n if n > 1e-6 else np.array([1.0, 0.0])
        p = target - u * distance
        return Goal((p[0], p[1], height), heading=math.atan2(u[1], u[0]), label="vicinity",
                    tolerance=tolerance)
    return make


def approach_point(ctx: MissionContext, target: np.ndarray, height: float) -> np.ndarray:
    """Cup point ``targets.approach_distance`` short of ``target`` (x-y) on the line from
    the base, at ``height`` (world z)."""
    d = np.asarray(target[:2], dtype=float) - ctx.base_pose[:2]
    n = float(np.hypot(*d))
    u = d / n if n > 1e-6 else np.array([math.cos(ctx.base_pose[2]),
                                         math.sin(ctx.base_pose[2])])
    p = np.asarray(target[:2]) - u * ctx.scenario.targets["approach_distance"]
    return np.array([p[0], p[1], height])
