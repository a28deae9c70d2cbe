"""The go-to behaviour of mission I: plan to a base pose over the SLAM map and drive there
with the DWA (:class:`NavigateTo`, on :class:`~.navigator.Navigator`)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from py_trees.common import Status

from taskprio.navigation import DwaStatus

from .behaviours import MissionBehaviour
from .context import MissionContext
from .navigator import Navigator

if TYPE_CHECKING:
    from .exploration import WatchForObjects

__all__ = ["NavigateTo"]


class NavigateTo(MissionBehaviour):
    """Plan (OMPL) to a base pose and drive there (DWA); replan when the path is blocked or
    the DWA is stuck (up to ``max_replans`` times). SUCCESS at the goal, FAILURE with a
    named reason (unreachable, stuck, timeout)."""

    moves_robot = True

    def __init__(self, name: str, ctx: MissionContext, nav: Navigator,
                 target: Callable[[], tuple[np.ndarray, float | None]],
                 timeout: float = 240.0, max_replans: int = 4, search_radius: float = 0.3,
                 what: str | Callable[[], str] = "goal",
                 watcher: WatchForObjects | None = None) -> None:
        super().__init__(name, ctx)
        self.nav, self.target = nav, target
        #: Keeps looking for boxes on the way (obstacles below the lidar's plane).
        self.watcher = watcher
        self.timeout, self.max_replans = timeout, max_replans
        self.search_radius, self._what = search_radius, what

    @property
    def what(self) -> str:
        """What the goal is, for failure reasons ("pick vicinity of marker 2")."""
        return self._what() if callable(self._what) else self._what

    def initialise(self) -> None:
        super().initialise()
        self.replans = 0
        self.approaches = 0
        self.nav.tight(False)
        self.nav.avoid.clear()
        self._target()

    def _target(self) -> None:
        """Ask for the goal: ``(xy, yaw)`` or ``(xy, yaw, final)``; a goal that is not final
        is a step towards the target, after which the target is asked for again."""
        try:
            goal = self.target()
        except ValueError as exc:
            self.plan_error = str(exc)
            return
        self.final = bool(goal[2]) if len(goal) > 2 else True
        # A step towards a target is for the lidar to see its surroundings (all round):
        # any heading will do there. Made to face the target, the base turned in a gap
        # too narrow to turn in, was boxed in and backed out, and the next try went to the
        # same spot (a generated layout failed so after 4 replans).
        self.goal_xy, self.goal_yaw = goal[0], (goal[1] if self.final else None)
        ok, why = self.nav.plan(self.goal_xy, self.goal_yaw, self.search_radius)
        self.plan_error = "" if ok else why

    def update(self) -> Status:
        if self.plan_error:
            self.nav.stop()
            return self.failure(f"{self.what} unreachable: {self.plan_error}")
        if self.ctx.time - self.start_time > self.timeout:
            self.nav.stop()
            return self.failure(f"timed out after {self.timeout:.0f} s driving to the {self.what}")
        if self.nav.blocked():
            self.ctx.say(f"{self.name}: replanning (the map changed under the path)")
            ok, err = self.nav.plan(self.goal_xy, self.goal_yaw, self.search_radius)
            if not ok:
                self.nav.stop()
                return self.failure(f"{self.what} unreachable after the map changed: {err}")
        if self.watcher is not None:
            self.watcher.look()
        status = self.nav.drive()
        if status is DwaStatus.GOAL_REACHED:
            self.nav.stop()
            self.final_error = float(np.linalg.norm(self.ctx.base_pose[:2] - self.nav.path[-1]))
            if self.final:
                return Status.SUCCESS
            self.approaches += 1
            if self.approaches > 6:
                return self.failure(f"{self.what} not reachable: no free spot found after "
                                    f"{self.approaches} approaches")
            self._target()
            return Status.RUNNING
        if status is DwaStatus.STUCK and self.nav.dwa.cannot_turn_at_goal:
            # At the spot, without room to turn to face the target: another spot.
            self.nav.stop()
            self.replans += 1
            if self.replans > self.max_replans:
                return self.failure(f"{self.what} not reached after {self.max_replans} "
                                    f"replans: stuck ({self.nav.last_message})")
            self.nav.avoid.append(np.asarray(self.goal_xy, dtype=float)[:2].copy())
            self.ctx.say(f"{self.name}: no room to turn to face the target at "
                         f"{np.round(self.goal_xy, 2).tolist()}; choosing another spot")
            self._target()
            return Status.RUNNING
        if status is DwaStatus.STUCK:
            return self._replan(f"stuck ({self.nav.last_message})")
        return Status.RUNNING

    def _replan(self, why: str) -> Status:
        self.nav.stop()
        self.nav.tight(True)  # stuck: retry with the tight tuning
        self.replans += 1
        if self.replans > self.max_replans:
            return self.failure(f"{self.what} not reached after {self.max_replans} replans: {why}")
        self.ctx.say(f"{self.name}: replanning ({why})")
        ok, err = self.nav.plan(self.goal_xy, self.goal_yaw, self.search_radius)
        if not ok:
            return self.failure(f"{self.what} unreachable after replanning: {err}")
        return Status.RUNNING
