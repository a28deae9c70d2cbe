"""Where mission I's time goes: a per-phase breakdown of simulated and wall-clock time.

:class:`PhaseClock` is ticked by the mission's root once per tree tick. After each tick it
notes which phase the mission is in (what the running leaf of the tree is doing) and, on
the next tick, books the simulated and wall-clock seconds since then to that phase; the
wall-clock share therefore includes the simulator step, the SLAM update and the logging
that follow the tick. The summary gains ``time_breakdown_s`` (simulated seconds per phase,
summing to ``sim_time_s`` up to the last tick) and ``wall_breakdown_s`` (wall seconds per
phase), both in the order of :data:`PHASES`.

Phases:

* ``explore_frontiers``: choosing and driving to frontier goals (lidar exploration);
* ``explore_viewpoints``: driving to the camera coverage search's viewpoints;
* ``camera_sweeps``: turning in place at a viewpoint to sweep the camera over the floor;
* ``navigate_to_pick``, ``navigate_to_place``: plan + DWA to a pick or place vicinity;
* ``backing_out``: the navigator's recovery, reversing along the way it came;
* ``detect_again``: looking for the object's marker again from close;
* ``pick``: arm and whole-robot motions from the pick vicinity until the object is on the
  platform and the arm is home;
* ``place``: from taking the object off the platform until the arm is home again;
* ``relocalise``: the stops that re-localise the SLAM pose before a place;
* ``arm_start``: the arm's first move to its safe pose;
* ``other``: anything else (bookkeeping ticks, the end).
"""

from __future__ import annotations

import time
from collections.abc import Iterable

import py_trees
from py_trees.common import Status

__all__ = ["PHASES", "PhaseClock"]

PHASES = ("explore_frontiers", "explore_viewpoints", "camera_sweeps", "navigate_to_pick",
          "navigate_to_place", "backing_out", "detect_again", "pick", "place",
          "relocalise", "arm_start", "other")


class PhaseClock:
    """Per-phase simulated and wall-clock time of one mission I run (see the module
    docstring).

    Args:
        explore: the mission's :class:`~taskprio.missions.exploration.Explore` behaviour.
        nav: the mission's :class:`~taskprio.missions.navigator.Navigator` (its recovery
            state tells backing out from driving).
        leaves: ``(behaviour, phase)`` for the behaviours whose running means that phase;
            a composite or decorator stands for all its leaves; where a leaf is given
            twice (a relocalise inside the place), the first phase counts.
    """

    def __init__(self, explore: py_trees.behaviour.Behaviour, nav: object,
                 leaves: Iterable[tuple[py_trees.behaviour.Behaviour, str]]) -> None:
        self.explore, self.nav = explore, nav
        self.leaves: list[tuple[py_trees.behaviour.Behaviour, str]] = []
        seen: set[int] = set()
        for b, phase in leaves:  # the first phase given for a behaviour counts
            if phase not in PHASES:
                raise ValueError(f"unknown phase {phase!r} (one of {', '.join(PHASES)})")
            for d in b.iterate():
                if d.children or id(d) in seen:  # composites and decorators: their leaves
                    continue
                seen.add(id(d))
                self.leaves.append((d, phase))
        self.sim_s = dict.fromkeys(PHASES, 0.0)
        self.wall_s = dict.fromkeys(PHASES, 0.0)
        self._phase: str | None = None
        self._sim: float | None = None
        self._wall = 0.0
        self._last: int = 0

    def phase(self) -> str:
        """The phase the mission is in now (after a tick of the tree)."""
        ex = self.explore
        if getattr(self.nav, "_backing", None) is not None:
            return "backing_out"
        if ex.status == Status.RUNNING:
            if getattr(ex, "spinning", None) is not None:
                return "camera_sweeps"
            if getattr(ex, "search", None) is not None:
                return "explore_viewpoints"
            return "explore_frontiers"
        n = len(self.leaves)
        for k in range(n):  # the running leaf; most ticks it is the one of the last tick
            i = (self._last + k) % n
            b, phase = self.leaves[i]
            if b.status == Status.RUNNING:
                self._last = i
                return phase
        return "other"

    def book(self, sim_time: float) -> None:
        """Book the time since the last call to the phase seen then; note the phase now.
        Call once per tick, after the tree's tick (``sim_time``: simulated s)."""
        now = time.perf_counter()
        self.flush(sim_time, now)
        self._phase = self.phase()

    def flush(self, sim_time: float, now: float | None = None) -> None:
        """Book the time since the last :meth:`book` (at the end of the run)."""
        now = time.perf_counter() if now is None else now
        if self._phase is not None and self._sim is not None:
            self.sim_s[self._phase] += max(0.0, sim_time - self._sim)
            self.wall_s[self._phase] += max(0.0, now - self._wall)
        self._sim, self._wall = sim_time, now

    @property
    def current(self) -> str:
        """The phase noted at the last tick (``"other"`` before the first)."""
        return self._phase or "other"

    def summary(self) -> dict[str, dict[str, float]]:
        """``{"time_breakdown_s": ..., "wall_breakdown_s": ...}`` (phases with time only,
        in :data:`PHASES` order, s)."""
        return {
            "time_breakdown_s": {k: round(v, 2) for k, v in self.sim_s.items() if v > 0},
            "wall_breakdown_s": {k: round(v, 2) for k, v in self.wall_s.items() if v > 0},
        }
