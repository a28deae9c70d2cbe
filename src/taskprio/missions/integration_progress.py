"""Stall detection of mission I: a run that stops making progress ends promptly with a
named reason, instead of running on into its time-out.

Progress is any of: the SLAM map knows :attr:`ProgressWatch.min_area_m2` more floor, the
camera has seen :attr:`ProgressWatch.min_seen_cells` more floor cells, a wanted object was
found or placed, or a sub-task (a motion, a navigation to a pick or place) finished. The
mission's own parts already end what they can judge (a DWA stuck, a goal not reached in
time, a motion time-out); this catches what none of them sees, e.g. exploration that keeps
choosing goals it never reaches.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["ProgressWatch"]


class ProgressWatch:
    """Watches mission I's progress (see the module docstring).

    Args:
        ctx: the mission context (time, finished sub-tasks).
        grid: the SLAM occupancy grid (``unknown()``, ``resolution``).
        state: the mission's :class:`~taskprio.missions.integration_state.IntegrationState`.
        watcher: the marker watcher (its ``coverage`` grid, if any).
        stall_s: simulated seconds without progress that end the run.
        period: simulated seconds between checks.
    """

    #: New known floor that counts as progress, m^2.
    min_area_m2 = 0.25
    #: Newly seen floor cells (of the camera coverage grid) that count as progress.
    min_seen_cells = 20

    def __init__(self, ctx: Any, grid: Any, state: Any, watcher: Any, stall_s: float,
                 period: float = 5.0) -> None:
        if not (math.isfinite(stall_s) and stall_s > 0):
            raise ValueError(f"stall_s must be a positive number of seconds, got {stall_s!r}")
        self.ctx, self.grid, self.state, self.watcher = ctx, grid, state, watcher
        self.stall_s, self.period = float(stall_s), float(period)
        self._last_check = -math.inf
        self._last_progress = 0.0
        self._marks: tuple[float, int, int, int, int] | None = None

    def _measure(self) -> tuple[float, int, int, int, int]:
        known = float(np.count_nonzero(~self.grid.unknown())) * self.grid.resolution ** 2
        cov = getattr(self.watcher, "coverage", None)
        seen = 0 if cov is None else int(np.count_nonzero(cov.seen))
        st = self.state
        return known, seen, len(st.found), len(st.placed), len(self.ctx.subtasks)

    def stalled(self) -> str | None:
        """``None`` while the run progresses; once it has not for ``stall_s`` simulated
        seconds, a sentence saying so (the failure reason)."""
        now = float(self.ctx.time)
        if now - self._last_check < self.period:
            return None
        self._last_check = now
        marks = self._measure()
        old = self._marks
        if (old is None or marks[0] >= old[0] + self.min_area_m2
                or marks[1] >= old[1] + self.min_seen_cells or marks[2:] != old[2:]):
            self._marks, self._last_progress = marks, now
            return None
        if now - self._last_progress < self.stall_s:
            return None
        st = self.state
        return (f"no progress for {now - self._last_progress:.0f} s of simulated time (map "
                f"{marks[0]:.1f} m^2 known, objects found {len(st.found)}/{len(st.wanted)}, "
                f"placed {len(st.placed)}/{len(st.wanted)}, no sub-task finished)")
