"""Global path planning with OMPL over an inflated cost map.

:class:`PathPlanner` plans the robot centre's path in the plane (a round robot: the heading
does not change what it collides with) with RRTConnect, shortcuts and smooths it with
OMPL's path simplifier, and returns it densely interpolated together with the goal heading
(the local controller turns to it at the end). Validity is the cost map's
``traversable`` layer, checked along edges at a quarter cell with a square of a quarter
cell around each point, so a whole accepted edge lies in traversable cells.

Failures are named, not raised (:class:`PlanStatus`): a start in collision, a goal in
collision or outside the map, a goal in another traversable region than the start
(answered at once, without running OMPL), or no path found within the time limit. A start
that is clear of obstacles but inside the safety margin (the robot pressed to a wall) is
planned from the nearest traversable cell within ``start_escape_radius``.

:func:`path_blocked` tells whether a path (or its remainder) crosses cells that are no
longer traversable in a newer cost map, so the caller replans.

Frames: the cost map's map frame, m; headings in rad.
"""

from __future__ import annotations

import enum
import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from taskprio.navigation.costmap import CostMap
from taskprio.navigation.grid_path import grid_path
from taskprio.validation import check_vector

__all__ = ["PathPlanner", "Plan", "PlanStatus", "path_blocked", "path_length"]

class PlanStatus(enum.Enum):
    """Outcome of :meth:`PathPlanner.plan`."""

    OK = "ok"
    START_IN_COLLISION = "start_in_collision"
    GOAL_IN_COLLISION = "goal_in_collision"
    GOAL_UNREACHABLE = "goal_unreachable"
    NO_PATH = "no_path"


@dataclass(frozen=True)
class Plan:
    """A planned path.

    Attributes:
        status: :attr:`PlanStatus.OK` or the named failure.
        path: waypoints ``n x 2`` (map frame, m), start first, goal last; empty on failure.
        goal_yaw: heading wanted at the goal, rad (``None``: any).
        planning_time: seconds spent in OMPL.
        message: what went wrong, in words (when OK: empty, or how it was planned).
    """

    status: PlanStatus
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    goal_yaw: float | None = None
    planning_time: float = 0.0
    message: str = ""

    @property
    def ok(self) -> bool:
        """Whether a path was found."""
        return self.status is PlanStatus.OK

    @property
    def length(self) -> float:
        """Length of the path, m."""
        return path_length(self.path)


def path_length(path: np.ndarray) -> float:
    """Length of a polyline ``n x 2``, m."""
    p = np.asarray(path, dtype=float).reshape(-1, 2)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0


def _densify(path: np.ndarray, spacing: float) -> np.ndarray:
    out = [path[0]]
    for a, b in itertools.pairwise(path):
        n = max(math.ceil(np.linalg.norm(b - a) / spacing), 1)
        out.extend(a + (b - a) * (k / n) for k in range(1, n + 1))
    return np.array(out)


def path_blocked(costmap: CostMap, path: np.ndarray, start_index: int = 0) -> int | None:
    """Index of the first waypoint from ``start_index`` on (and of the segment after it)
    whose cells are no longer traversable in ``costmap``, or ``None`` if the rest of the
    path is clear."""
    p = np.asarray(path, dtype=float).reshape(-1, 2)
    if len(p) == 0 or start_index >= len(p):
        return None
    rest = p[start_index:]
    step = 0.5 * costmap.resolution
    for k in range(len(rest)):
        seg_end = rest[min(k + 1, len(rest) - 1)]
        n = max(math.ceil(np.linalg.norm(seg_end - rest[k]) / step), 1)
        pts = rest[k] + (seg_end - rest[k]) * (np.arange(n + 1)[:, None] / n)
        if not costmap.is_traversable(pts).all():
            return start_index + k
    return None


#: Default search budget of :class:`PathPlanner`: state validity checks for a first path
#: (about 1 s of search at the 470 000 checks a second measured on mission I maps here).
MAX_CHECKS = 500_000


class PathPlanner:
    """OMPL RRTConnect + simplification over a :class:`CostMap`. The path is shortcut and
    smoothed to the end, not for a time (a timed simplification made runs depend on the
    load of the machine).

    The search for a first path ends after ``max_checks`` state validity checks (a budget
    of work, so the same query gives the same answer on a loaded machine as on an idle
    one: a time budget made a sweep's run fail where the same layout, run alone,
    succeeded), or after ``time_limit`` seconds, a safety net that an idle machine does
    not reach.

    Args:
        time_limit: seconds OMPL may search for a first path at most.
        max_checks: state validity checks OMPL may make searching for a first path
            (``None``: the time limit alone).
        grid_fallback: where OMPL finds no path between two ends the map connects (a
            passage one or two cells wide), plan with :func:`~.grid_path.grid_path`
            instead (the plan's ``message`` says so).
        waypoint_spacing: spacing of the returned waypoints, m.
        start_escape_radius: how far a start inside the safety margin may be moved to the
            nearest traversable cell, m.
        seed: random seed, ``None`` for OMPL's own (a different path each run). With a
            seed, the planner's k-th plan seeds OMPL from ``(seed, k)`` before it searches,
            so a run (a mission, a test) plans the same paths whatever ran before it in the
            process. (Seeded once per process, as OMPL intends, the paths depended on the
            plans before: a test passed alone and failed after others.)
    """

    def __init__(
        self,
        time_limit: float = 5.0,
        waypoint_spacing: float = 0.1,
        start_escape_radius: float = 0.2,
        seed: int | None = 1,
        max_checks: int | None = MAX_CHECKS,
        grid_fallback: bool = True,
    ) -> None:
        for name, value in (("time_limit", time_limit), ("waypoint_spacing", waypoint_spacing)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        if max_checks is not None and not (isinstance(max_checks, int) and max_checks > 0):
            raise ValueError(f"max_checks must be a positive integer or None, got "
                             f"{max_checks!r}")
        self.time_limit = float(time_limit)
        self.max_checks = max_checks
        self.waypoint_spacing = float(waypoint_spacing)
        self.start_escape_radius = float(start_escape_radius)
        self.seed = seed
        self._plans = 0
        #: Validity checks of the last search (its share of ``max_checks``).
        self.last_checks = 0
        self.grid_fallback = bool(grid_fallback)

    def plan(
        self,
        costmap: CostMap,
        start: object,
        goal: object,
        goal_yaw: float | None = None,
    ) -> Plan:
        """A path from ``start`` to ``goal`` (map ``(x, y)``, m) over ``costmap``.

        Raises:
            ValueError: if ``start`` or ``goal`` is not two finite numbers or ``goal_yaw``
                is not finite. Everything else is a named :class:`PlanStatus`.
        """
        s = check_vector("start", np.asarray(start, dtype=float).reshape(-1)[:2], 2, ("x", "y"))
        g = check_vector("goal", np.asarray(goal, dtype=float).reshape(-1)[:2], 2, ("x", "y"))
        if goal_yaw is not None and not math.isfinite(goal_yaw):
            raise ValueError(f"goal_yaw must be finite, got {goal_yaw!r}")
        prefix = []
        if not costmap.is_traversable(s)[0]:
            if costmap.is_lethal(s)[0] or costmap.clearance(s)[0] <= 0.0:
                return Plan(PlanStatus.START_IN_COLLISION, goal_yaw=goal_yaw,
                            message=f"start {s.tolist()} overlaps an obstacle "
                            f"(clearance {costmap.clearance(s)[0]:.3f} m)")
            near = costmap.nearest_traversable(s, self.start_escape_radius)
            if near is None:
                return Plan(PlanStatus.START_IN_COLLISION, goal_yaw=goal_yaw,
                            message=f"no traversable cell within {self.start_escape_radius} m "
                            f"of start {s.tolist()}")
            prefix, s = [s], near
        if not costmap.is_traversable(g)[0]:
            return Plan(PlanStatus.GOAL_IN_COLLISION, goal_yaw=goal_yaw,
                        message=f"goal {g.tolist()} is not traversable (clearance "
                        f"{costmap.clearance(g)[0]:.3f} m, or unknown / outside the map)")
        if not costmap.connected(s, g):
            return Plan(PlanStatus.GOAL_UNREACHABLE, goal_yaw=goal_yaw,
                        message=f"goal {g.tolist()} lies in another free region than the start")
        path, elapsed = self._solve(costmap, s, g)
        note = ""
        if path is None and self.grid_fallback:
            # The map connects both ends (checked above): a narrow passage RRTConnect did
            # not find within its budget. The grid search over the same cells does.
            path = grid_path(costmap, s, g)
            note = (f"OMPL found no path in {self.last_checks} state checks; "
                    "planned on the grid")
        if path is None:
            return Plan(PlanStatus.NO_PATH, goal_yaw=goal_yaw, planning_time=elapsed,
                        message=f"OMPL found no path in {self.last_checks} state checks "
                                f"({elapsed:.2f} s)")
        if prefix:
            path = np.vstack([prefix, path])
        return Plan(PlanStatus.OK, _densify(path, self.waypoint_spacing), goal_yaw, elapsed,
                    message=note)

    def _solve(
        self, costmap: CostMap, s: np.ndarray, g: np.ndarray
    ) -> tuple[np.ndarray | None, float]:
        import time

        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou

        if self.seed is not None:
            # OMPL seeds each generator it creates (a new one per sampler, so per plan) from
            # one seed generator; re-seeding that makes this plan's draws repeatable. OMPL
            # logs an error that "sampling will not be deterministic" (true only of
            # generators made before), hence the silence around it.
            ou.setLogLevel(ou.LOG_NONE)
            ou.RNG.setSeed((int(self.seed) * 1_000_003 + self._plans) % 2_147_483_646 + 1)
            self._plans += 1
        ou.setLogLevel(ou.LOG_WARN)
        space = ob.RealVectorStateSpace(2)
        bounds = ob.RealVectorBounds(2)
        x0, y0 = costmap.origin
        bounds.setLow(0, x0)
        bounds.setHigh(0, x0 + costmap.shape[0] * costmap.resolution)
        bounds.setLow(1, y0)
        bounds.setHigh(1, y0 + costmap.shape[1] * costmap.resolution)
        space.setBounds(bounds)
        ss = og.SimpleSetup(space)
        trav, res = costmap.traversable, costmap.resolution

        # OMPL checks an edge at points 0.25 cell apart. A point is valid when the square
        # of a quarter cell around it lies in traversable cells, so the whole edge does (a
        # thin cut across a blocked cell's corner between two checked points would
        # otherwise pass here and fail path_blocked's check later): on a grid of quarter
        # cells, a quarter cell is safe when it and its 8 neighbours are traversable.
        # Near the start and the goal (which only need their own cell traversable) the
        # cell alone counts.
        sub = 4
        fine = np.pad(np.repeat(np.repeat(trav, sub, axis=0), sub, axis=1), 1)
        safe = fine[1:-1, 1:-1].copy()
        for di in (0, 1, 2):
            for dj in (0, 1, 2):
                safe &= fine[di:di + fine.shape[0] - 2, dj:dj + fine.shape[1] - 2]
        ends = ((float(s[0]), float(s[1])), (float(g[0]), float(g[1])))
        fres = res / sub

        checks = [0]

        def valid(state: object) -> bool:
            checks[0] += 1
            x, y = state[0], state[1]
            # The same cell arithmetic as CostMap.cells (floor of a true division).
            i, j = math.floor((x - x0) / fres), math.floor((y - y0) / fres)
            if not (0 <= i < safe.shape[0] and 0 <= j < safe.shape[1]):
                return False
            if safe[i, j]:
                return True
            return bool(trav[i // sub, j // sub]) and any(
                abs(x - ex) <= res and abs(y - ey) <= res for ex, ey in ends)

        ss.setStateValidityChecker(valid)
        # The resolution is a fraction of the space's largest extent (its diagonal).
        extent = space.getMaximumExtent()
        ss.getSpaceInformation().setStateValidityCheckingResolution(0.25 * res / extent)
        a, b = space.allocState(), space.allocState()
        a[0], a[1] = float(s[0]), float(s[1])
        b[0], b[1] = float(g[0]), float(g[1])
        ss.setStartAndGoalStates(a, b, 0.5 * res)
        ss.setPlanner(og.RRTConnect(ss.getSpaceInformation()))
        t0 = time.perf_counter()
        deadline, budget = t0 + self.time_limit, self.max_checks or math.inf
        done = ob.PlannerTerminationCondition(
            lambda: checks[0] >= budget or time.perf_counter() > deadline)
        solved = ss.solve(done)
        self.last_checks = checks[0]
        if not solved or not ss.haveExactSolutionPath():
            return None, time.perf_counter() - t0
        # Shortcut and smooth to the end, not for a time: a timed simplification draws as
        # many random numbers as the CPU allows, so the same run differed with the load.
        ss.simplifySolution(0.0)
        elapsed = time.perf_counter() - t0
        path = ss.getSolutionPath()
        pts = np.array([[path.getState(k)[0], path.getState(k)[1]]
                        for k in range(path.getStateCount())])
        pts[0], pts[-1] = s, g
        return pts, elapsed
