"""Subtree: pick an object from above (fig. 6): offset, down, suction, lift.

The whole-robot variant can run inside the obstacle-avoidance scope (the obstacle task on
the base around the object, highest priority) and lift with solution weighting; both
scopes restore on any outcome (see :mod:`~taskprio.missions.switches`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import py_trees

from ..behaviours import PickObject
from ..context import Goal, MissionContext
from ..switches import obstacle_avoidance, weighting
from .motion import move_to_goal

__all__ = ["pick"]


def pick(ctx: MissionContext, top: Callable[[], np.ndarray], controller: str = "whole",
         clearance: float | None = None, *,
         obstacle: Callable[[], np.ndarray] | None = None, obstacle_label: str = "object",
         lift_weighting: bool = False, skip_offset_if_there: bool = False,
         lift_name: str = "Move Up with Object") -> list[py_trees.behaviour.Behaviour]:
    """Go To Offset (``clearance`` above ``top()``), Move Down to Pick, Pick_Object, lift.

    Args:
        top: the object's top centre (world NED, m), read when each motion starts.
        controller: ``"arm"`` (base still) or ``"whole"``.
        clearance: offset height above the top, m (default ``targets.clearance``).
        obstacle: run the whole pick with the obstacle task around ``obstacle()``.
        obstacle_label: the scope's label (``"Obstacle avoidance (object)"``).
        lift_weighting: lift with solution weighting (the base moves less).
        skip_offset_if_there: the offset motion is FindLocation (skipped when there).
        lift_name: name of the lift motion.
    """
    h = float(ctx.scenario.targets["clearance"] if clearance is None else clearance)

    def above() -> Goal:
        return Goal(tuple(np.asarray(top()) - [0.0, 0.0, h]), controller=controller,
                    label="above object")

    def at_top() -> Goal:
        return Goal(tuple(np.asarray(top())), controller=controller, label="object")

    def lift() -> Goal:
        return Goal(tuple(np.asarray(top()) - [0.0, 0.0, h]), controller=controller,
                    label="lift")

    lift_steps = move_to_goal(ctx, lift_name, lift)
    if lift_weighting:
        lift_steps = [lift_steps[0], weighting(ctx, [lift_steps[1]])]
    steps: list[py_trees.behaviour.Behaviour] = [
        *move_to_goal(ctx, "Go To Offset", above, skip_if_there=skip_offset_if_there),
        *move_to_goal(ctx, "Move Down to Pick", at_top),
        PickObject("Pick_Object", ctx),
        *lift_steps,
    ]
    if obstacle is None:
        return steps
    return [obstacle_avoidance(ctx, obstacle_label, obstacle, steps)]
