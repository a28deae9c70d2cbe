"""Subtrees: go to a target with the base among known objects (dead reckoning), and back.

:class:`~taskprio.missions.navigate.DriveBase` turns, drives and turns around the objects
the mission knows of to an approach pose facing the target; then the whole robot brings
the cup to the vicinity. (Mission I navigates over its SLAM map instead: see
:mod:`~taskprio.missions.subtrees.explore`.)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import py_trees

from ..behaviours import AdjustEE
from ..context import Goal, MissionContext
from ..navigate import DriveBase, approach_pose
from .motion import move, move_to_goal

__all__ = ["drive_home", "drive_to_approach", "go_to_vicinity", "return_to_start"]


def drive_to_approach(ctx: MissionContext, name: str, target: Callable[[], np.ndarray],
                      distance: float | None = None, exclude: tuple[str, ...] = ()
                      ) -> DriveBase:
    """Drive the base (turn, drive, turn, around known objects) to where it faces
    ``target()`` with the cup ``distance`` (default ``targets.approach_distance``) short
    of it, from ``targets.approach_side``."""
    t = ctx.scenario.targets

    def goal() -> tuple[np.ndarray, float]:
        d = t["approach_distance"] if distance is None else distance
        base, heading, _ = approach_pose(ctx, target(), d, t["approach_side"], exclude)
        return base, heading

    return DriveBase(name, ctx, goal, exclude=exclude)


def go_to_vicinity(ctx: MissionContext, drive_name: str, name: str,
                   target: Callable[[], np.ndarray], goal: Callable[[], Goal],
                   distance: float | None = None) -> list[py_trees.behaviour.Behaviour]:
    """Go-to with navigation: :func:`drive_to_approach` ``target()``, then the whole robot
    to ``goal()`` (the cup near the target)."""
    return [drive_to_approach(ctx, drive_name, target, distance),
            *move_to_goal(ctx, name, goal)]


def drive_home(ctx: MissionContext) -> DriveBase:
    """Drive the base back to its start pose around the known objects (placed ones too)."""
    start = ctx.scenario.world.start_pose
    return DriveBase("Drive back to start", ctx,
                     lambda: (np.array(start[:2]), float(start[2])))


def return_to_start(ctx: MissionContext, arm_home_name: str
                    ) -> Sequence[py_trees.behaviour.Behaviour]:
    """Arm home, drive back to the start pose, the cup where Adjust_EE put it at the
    start (around everything the mission knows of, the objects it placed included)."""
    w = ctx.scenario.world
    home_ee = ctx.whole.ee_position(np.array([*w.start_pose, *ctx.scenario.home_arm]))
    return [AdjustEE(arm_home_name, ctx), drive_home(ctx),
            *move(ctx, "Return to start", lambda: home_ee, "whole")]
