"""Scoped switches of the controller: py_trees' context-switch idiom.

A mode that holds for a stretch of a mission (the obstacle task on the base, solution
weighting) is a behaviour that switches it on in ``initialise``, stays RUNNING, and puts
back what was there before in ``terminate``. It runs in a
:class:`~py_trees.composites.Parallel` beside the work it scopes (see
:func:`scoped`): when the work succeeds or fails, or the parallel is interrupted from
above (a higher-priority branch, a time-out, the runner stopping the tree on Ctrl-C),
py_trees stops the switch and ``terminate`` restores the mode. So no failure, interruption
or time-out of the work ever leaves the mode on (py_trees' demo "context switching" has the
same shape)::

    Parallel "Obstacle avoidance (object)" (SuccessOnOne)
    |- ObstacleAvoidanceScope "Obstacle avoidance on (object)"   (RUNNING until stopped)
    '- Sequence: offset -> down -> pick -> lift

Nested scopes restore in the reverse order, each the value it found.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import py_trees
from py_trees.common import ParallelPolicy, Status

from .behaviours import MissionBehaviour
from .context import MissionContext

__all__ = ["ObstacleAvoidanceScope", "ScopedSwitch", "WeightingScope", "obstacle_avoidance",
           "scoped", "weighting"]


class ScopedSwitch(MissionBehaviour):
    """Base of the scoped switches: :meth:`switch_on` in ``initialise`` (after saving
    :meth:`current`), RUNNING on every tick, :meth:`restore` of the saved value in
    ``terminate`` whatever the reason (SUCCESS, FAILURE or INVALID: interrupted)."""

    records_subtask = False

    def __init__(self, name: str, ctx: MissionContext) -> None:
        super().__init__(name, ctx)
        self._saved: Any = None
        self._active = False

    def current(self) -> Any:
        """The value the switch changes, as it is now."""
        raise NotImplementedError

    def switch_on(self) -> None:
        """Change the value for the scope."""
        raise NotImplementedError

    def restore(self, saved: Any) -> None:
        """Put ``saved`` (what :meth:`current` said before :meth:`switch_on`) back."""
        raise NotImplementedError

    def initialise(self) -> None:
        super().initialise()
        self._saved = self.current()
        self._active = True
        self.switch_on()

    def update(self) -> Status:
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if self._active:
            self._active = False
            self.restore(self._saved)
            self._saved = None
        super().terminate(new_status)


class ObstacleAvoidanceScope(ScopedSwitch):
    """The set-based obstacle task on the base around ``centre()`` (a world point, computed
    when the scope starts) for as long as the scope runs. While on, it is the top-priority
    task of every whole-robot motion that starts inside the scope (tasks G, H, I)."""

    def __init__(self, name: str, ctx: MissionContext,
                 centre: Callable[[], np.ndarray]) -> None:
        super().__init__(name, ctx)
        self.centre = centre

    def current(self) -> Any:
        return self.ctx.obstacle

    def switch_on(self) -> None:
        ctx = self.ctx
        ctx.obstacle = ctx.controllers.obstacle_around(self.centre())
        ctx.say(ctx.controllers.describe_obstacle(ctx.obstacle))

    def restore(self, saved: Any) -> None:
        self.ctx.obstacle = saved
        self.ctx.say("obstacle avoidance off" if saved is None
                     else "obstacle avoidance back to the enclosing scope's")


class WeightingScope(ScopedSwitch):
    """Solution weighting of the whole-robot controller (``lift_weights``: the base moves
    less) for the motions that start inside the scope (the report's SendFlag pair)."""

    def current(self) -> Any:
        return self.ctx.weights

    def switch_on(self) -> None:
        self.ctx.weights = np.array(self.ctx.settings.lift_weights)
        self.ctx.say("solution weighting on")

    def restore(self, saved: Any) -> None:
        self.ctx.weights = saved
        self.ctx.say("solution weighting off" if saved is None
                     else "solution weighting back to the enclosing scope's")


def scoped(name: str, switch: ScopedSwitch,
           work: Sequence[py_trees.behaviour.Behaviour]) -> py_trees.composites.Parallel:
    """``switch`` in a Parallel beside ``work`` (one behaviour, or a memory Sequence of
    several): SUCCESS when the work succeeds, FAILURE when it fails; the switch is restored
    either way, and when the parallel is interrupted."""
    if not work:
        raise ValueError(f"scope {name!r} has no work to scope")
    body = (work[0] if len(work) == 1
            else py_trees.composites.Sequence(f"{name}: work", memory=True, children=list(work)))
    return py_trees.composites.Parallel(name, policy=ParallelPolicy.SuccessOnOne(),
                                        children=[switch, body])


def obstacle_avoidance(ctx: MissionContext, label: str, centre: Callable[[], np.ndarray],
                       work: Sequence[py_trees.behaviour.Behaviour]
                       ) -> py_trees.composites.Parallel:
    """``work`` with the obstacle task on around ``centre()``: the scope
    ``"Obstacle avoidance (label)"`` with its switch ``"Obstacle avoidance on (label)"``."""
    return scoped(f"Obstacle avoidance ({label})",
                  ObstacleAvoidanceScope(f"Obstacle avoidance on ({label})", ctx, centre), work)


def weighting(ctx: MissionContext, work: Sequence[py_trees.behaviour.Behaviour],
              label: str = "lift") -> py_trees.composites.Parallel:
    """``work`` with solution weighting on: the scope ``"Weighting (label)"``."""
    return scoped(f"Weighting ({label})", WeightingScope(f"SendFlag: weighting on ({label})",
                                                         ctx), work)
