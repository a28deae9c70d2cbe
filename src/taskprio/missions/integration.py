"""Mission I, the integration task (report section 5.3, fig. 21): explore an unknown area
with pose-graph ICP SLAM, find the wanted ArUco-marked objects on the way, fetch each one
(plan with OMPL, drive with DWA, detect again from close, pick with the whole robot and the
obstacle task highest, carry it on the platform) and place it at its place location; end
when the area is explored and every object found is placed.

The robot is given the wanted marker ids and one place location per id, never the objects'
positions. Everything it does uses the SLAM pose (:class:`SlamEstimator` replaces the
context's dead reckoning). Tree::

    Task I (built from the shared subtrees of taskprio.missions.subtrees)
    |- Adjust_EE
    |- Repeat until explored: Cycle
    |    |- Explore + detect (parallel, first success wins)
    |    |    |- Explore (frontiers, then a camera sweep from viewpoints)
    |    |    '- Watch for wanted markers
    |    '- Fetch if an object is waiting
    |         |- Go to pick vicinity (plan + DWA) -> Detect again -> ArUco offset
    |         |- obstacle on -> offset -> down -> pick -> up -> obstacle off
    |         |- onto the platform -> arm home -> Go to place vicinity (plan + DWA)
    |         '- from the platform -> obstacle on -> place -> up -> arm home -> obstacle off
    '- Every wanted object placed?
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import py_trees
from py_trees.common import Status

from taskprio.interface import NotAvailableError
from taskprio.navigation import (
    CostMap,
    DwaStatus,
    DynamicWindow,
    FrontierExplorer,
    PathPlanner,
    path_blocked,
)

from .behaviours import (
    AdjustEE,
    MissionBehaviour,
)
from .context import MissionContext
from .slam_estimator import SlamEstimator
from .subtrees import (
    PlatformHeights,
    carry_and_place,
    explore_then_fetch,
    floor_heights,
    pick,
)
from .targets import IntegrationTargets

__all__ = ["IntegrationState", "Navigator", "parse_targets", "task_i"]

Seq = py_trees.composites.Sequence


# ----------------------------------------------------------------------------- scenario
def parse_targets(parser: Any, t: dict, world: Any) -> IntegrationTargets:
    """``[targets]`` of mission I (its registry record's parser; the scenario parser names
    file and key in every error)."""
    s = "targets"
    known = {"marker_ids", "places", "object_size", "marker_size", "clearance",
             "place_clearance", "vicinity_distance", "place_distance", "detection_range",
             "map_size", "require_all", "detection_period", "wall_timeout_s",
             "place_tolerance"}
    parser.unknown(t, s, known)
    ids = t.get("marker_ids")
    if (not isinstance(ids, list) or not ids or len(set(ids)) != len(ids)
            or not all(isinstance(i, int) and not isinstance(i, bool) and 0 <= i < 50
                       for i in ids)):
        raise parser.fail("targets.marker_ids", ids, "must be a non-empty list of distinct "
                          "marker ids 0..49")
    from .integration_checks import parse_places

    out: dict[str, Any] = {
        "marker_ids": ids,
        "places": parse_places(parser, ids, t.get("places")),  # list or {id = [x, y]}
        "object_size": parser.vector(t, s, "object_size", 3, (0.10, 0.10, 0.12),
                                     positive=True),
        "marker_size": parser.number(t, s, "marker_size", 0.075, positive=True),
        "clearance": parser.number(t, s, "clearance", 0.06, positive=True),
        "place_clearance": parser.number(t, s, "place_clearance", 0.01, minimum=0.0),
        "vicinity_distance": parser.number(t, s, "vicinity_distance", 0.6, positive=True),
        "place_distance": parser.number(t, s, "place_distance", 0.5, positive=True),
        "detection_range": parser.number(t, s, "detection_range", 2.5, positive=True),
        "detection_period": parser.number(t, s, "detection_period", 0.5, positive=True),
        "map_size": parser.number(t, s, "map_size", 16.0, positive=True),
        "wall_timeout_s": parser.number(t, s, "wall_timeout_s", 900.0, positive=True),
        "place_tolerance": parser.number(t, s, "place_tolerance", 0.03, positive=True),
    }
    require_all = t.get("require_all", True)
    if not isinstance(require_all, bool):
        raise parser.fail("targets.require_all", require_all, "must be true or false")
    out["require_all"] = require_all
    return IntegrationTargets(**out)


# ----------------------------------------------------------------------------- state
@dataclass
class IntegrationState:
    """What mission I knows about the objects: where the wanted ones were seen (object top
    centre, world), which one is being fetched, which are placed."""

    wanted: list[int]
    places: dict[int, np.ndarray]
    found: dict[int, np.ndarray] = field(default_factory=dict)
    placed: dict[int, np.ndarray] = field(default_factory=dict)
    current: int | None = None
    explored: bool = False
    ignored: set[int] = field(default_factory=set)

    def waiting(self) -> list[int]:
        """Found, not yet placed ids."""
        return [i for i in self.wanted if i in self.found and i not in self.placed]

    def missing(self) -> list[int]:
        """Wanted ids never seen."""
        return [i for i in self.wanted if i not in self.found]


class Navigator:
    """Global planning over the SLAM map and DWA driving, for the mission's behaviours.

    Known objects (seen and not picked, or placed) are added to the map as round obstacles,
    since a low box may be under the lidar's plane.
    """

    def __init__(self, ctx: MissionContext, estimator: SlamEstimator,
                 object_radius: float) -> None:
        self.ctx = ctx
        self.estimator = estimator
        p = ctx.robot.params
        self.planner = PathPlanner(time_limit=1.0)
        max_v = min(p.max_linear_velocity, ctx.settings.max_velocity[0])
        max_w = min(p.max_angular_velocity, ctx.settings.max_velocity[1])
        self.dwa = DynamicWindow(p, max_linear_velocity=max_v, max_angular_velocity=max_w)
        self.dwa_period = self.dwa.config.dt
        #: The DWA's tuning, and a tight one for a retry after it got stuck (a gap that
        #: the path fits through but the comfort margin shuns): the hard margin 3 cm, no
        #: comfort term. Back to normal at every new goal.
        self.normal_config = self.dwa.config
        self.tight_config = dataclasses.replace(self.normal_config, safety_margin=0.03,
                                                weight_comfort=0.0)
        self.object_radius = float(object_radius)
        #: Clearance of planned paths from walls beyond the body, m (8 cm left the body
        #: 2-4 cm from a block's corner, 12 cm made the robot drive 60 % farther).
        self.margin = 0.10
        #: The margin of the second try, where no path keeps ``margin`` (a gap between
        #: furniture and a wall or a post that the base fits through with the DWA's 5 cm),
        #: m; the explorer's second pass and the approach to a target use it too.
        self.narrow_margin = 0.05
        #: Margin of the current path (its blocked check uses the same cost map).
        self.path_margin = self.margin
        self.objects: dict[str, np.ndarray] = {}
        self._cache: dict[float, tuple[tuple[int, int], CostMap]] = {}
        self._objects_version = 0
        self._last_dwa = -math.inf
        self._command = (0.0, 0.0)
        self.path = np.zeros((0, 2))
        self.path_map_version = -1
        #: Distance driven under DWA, m.
        self.distance = 0.0
        self._last_pose: np.ndarray | None = None
        self.last_message = ""
        self.goal_yaw: float | None = None
        #: Backing out when the DWA is stuck: speed (m/s), distance (m), times per path.
        #: Off by default (0 times): not shown to help (the one wedge seen, a box placed
        #: behind the platform and a wall ahead, leaves no way back either), and a run
        #: with it on failed where one without had succeeded (cause not isolated).
        self.backoff_speed, self.backoff_distance, self.max_backoffs = 0.1, 0.4, 0
        self._backoffs = 0
        self._backing: np.ndarray | None = None

    def tight(self, on: bool) -> None:
        """Drive with the tight DWA tuning (after getting stuck) or the normal one."""
        self.dwa.config = self.tight_config if on else self.normal_config

    def set_object(self, key: str, xy: np.ndarray | None) -> None:
        """Add (or with ``None`` remove) a known object obstacle at ``xy``."""
        if xy is None:
            self.objects.pop(key, None)
        else:
            self.objects[key] = np.asarray(xy, dtype=float)[:2].copy()
        self._objects_version += 1

    def costmap(self, unknown_is_free: bool = False, margin: float | None = None) -> CostMap:
        """The inflated cost map of the current SLAM map with ``margin`` (default
        :attr:`margin`; cached per map version)."""
        margin = self.margin if margin is None else float(margin)
        key = (self.estimator.map_version, self._objects_version)
        cached = self._cache.get(margin)
        if cached is not None and cached[0] == key and not unknown_is_free:
            return cached[1]
        grid = self.estimator.grid
        if self.objects:
            grid = copy.copy(grid)
            grid.log_odds = self.estimator.grid.log_odds.copy()
            rows, cols = np.indices(grid.shape)
            centres = grid.origin + (np.stack([rows, cols], axis=-1) + 0.5) * grid.resolution
            for xy in self.objects.values():
                inside = np.linalg.norm(centres - xy, axis=-1) <= self.object_radius
                grid.log_odds[inside] = grid.clamp
        cm = CostMap(grid, self.ctx.robot.params.body_radius, safety_margin=margin,
                     unknown_is_free=unknown_is_free)
        if not unknown_is_free:
            self._cache[margin] = (key, cm)
        return cm

    def plan(self, goal_xy: np.ndarray, goal_yaw: float | None,
             search_radius: float = 0.0) -> tuple[bool, str]:
        """Plan from the SLAM pose to ``goal_xy`` (or the nearest traversable point within
        ``search_radius``); on success the DWA follows the new path. Where no path keeps
        :attr:`margin` from the map, a path that keeps :attr:`narrow_margin` will do."""
        first = ""
        for margin in (self.margin, self.narrow_margin):
            ok, why = self._plan(margin, goal_xy, goal_yaw, search_radius)
            if ok:
                return True, ""
            first = first or why
        return False, first

    def _plan(self, margin: float, goal_xy: np.ndarray, goal_yaw: float | None,
              search_radius: float) -> tuple[bool, str]:
        cm = self.costmap(margin=margin)
        here = self.ctx.base_pose
        goal = np.asarray(goal_xy, dtype=float)[:2]
        if search_radius > 0 and not cm.is_traversable(goal)[0]:
            near = cm.nearest_traversable(goal, search_radius)
            if near is not None:
                goal = near
        start = here[:2]
        prefix = None
        if not cm.is_traversable(start)[0]:
            # Pressed against an obstacle in the map (the DWA keeps to the scan's clearance,
            # the map inflates more): plan from the nearest free spot, back off to it first.
            near = cm.nearest_traversable(start, 0.5)
            if near is not None:
                prefix, start = start, near
        plan = self.planner.plan(cm, start, goal, goal_yaw)
        if not plan.ok:
            return False, f"{plan.status.value}: {plan.message}"
        path = plan.path if prefix is None else np.vstack([prefix, plan.path])
        self.path = path
        self.goal_yaw = goal_yaw
        self._backoffs = 0
        self._backing = None
        self.path_margin = margin
        self.path_map_version = self.estimator.map_version
        self.dwa.set_path(path, goal_yaw)
        self.dwa.reset_velocity(*self.estimator.velocity)
        self._last_dwa = -math.inf
        return True, ""

    def blocked(self) -> bool:
        """Whether the map changed under the rest of the path so that it is now blocked."""
        if self.estimator.map_version == self.path_map_version or len(self.path) == 0:
            return False
        self.path_map_version = self.estimator.map_version
        cm = self.costmap(margin=self.path_margin)
        # Where the robot stands pressed to an obstacle (a path from there begins with a
        # step out to free space) the path's first cells are not traversable: that is
        # not a blocked path, the DWA keeps the scan's clearance there.
        start, here = self.dwa.path_index, self.ctx.base_pose[:2]
        while (start < len(self.path) - 1 and not cm.is_traversable(self.path[start])[0]
               and np.linalg.norm(self.path[start] - here) < 0.3):
            start += 1
        return path_blocked(cm, self.path, start) is not None

    def drive(self) -> DwaStatus:
        """One control tick: a new DWA command every ``dwa_period``, held in between."""
        ctx = self.ctx
        pose = ctx.base_pose
        if self._last_pose is not None:
            self.distance += float(np.linalg.norm(pose[:2] - self._last_pose[:2]))
        self._last_pose = pose
        status = DwaStatus.MOVING
        if ctx.time - self._last_dwa >= self.dwa_period - 1e-9:
            self._last_dwa = ctx.time
            obstacles = self.estimator.scan_obstacles()
            extra = [xy + self.object_radius * np.array([math.cos(a), math.sin(a)])
                     for xy in self.objects.values() for a in np.linspace(0, 2 * np.pi, 12)]
            if extra:
                obstacles = np.vstack([obstacles, np.array(extra)])
            if self._backing is not None:
                self._back_step(pose, obstacles)
            else:
                cmd = self.dwa.step(pose, obstacles)
                self._command = (cmd.v, cmd.w)
                status = cmd.status
                self.last_message = cmd.message
                if status is DwaStatus.STUCK and self._start_backing(pose, obstacles):
                    status = DwaStatus.MOVING
        ctx.command_whole(np.array([self._command[0], self._command[1], 0.0, 0.0, 0.0, 0.0]))
        return status

    def _start_backing(self, pose: np.ndarray, obstacles: np.ndarray) -> bool:
        """The DWA (forwards only) is stuck: back straight out, up to
        :attr:`backoff_distance`, if the way behind keeps the footprint clear (a dead end
        with a box placed in front, a spot too tight to turn in). At most
        :attr:`max_backoffs` times per path; then the stuck stands."""
        if self._backoffs >= self.max_backoffs:
            return False
        now = self.dwa.straight_clearance(pose, obstacles, 0.0)
        floor = min(self.dwa.config.safety_margin, now) - 1e-3
        if self.dwa.straight_clearance(pose, obstacles, -0.05) < floor:
            return False
        self._backoffs += 1
        self._backing = pose[:2].copy()
        self._command = (-self.backoff_speed, 0.0)
        self.ctx.say(f"stuck ({self.last_message}): backing out, up to "
                     f"{self.backoff_distance:.2f} m")
        return True

    def _back_step(self, pose: np.ndarray, obstacles: np.ndarray) -> None:
        assert self._backing is not None
        now = self.dwa.straight_clearance(pose, obstacles, 0.0)
        floor = min(self.dwa.config.safety_margin, now) - 1e-3
        if (np.linalg.norm(pose[:2] - self._backing) >= self.backoff_distance
                or self.dwa.straight_clearance(pose, obstacles, -0.05) < floor):
            # Out (or the way behind closes): follow the path again, stuck timer reset.
            self._backing = None
            self._command = (0.0, 0.0)
            self.dwa.set_path(self.path, self.goal_yaw)
            self.dwa.reset_velocity()
            return
        self._command = (-self.backoff_speed, 0.0)

    def stop(self) -> None:
        self._backing = None
        self._command = (0.0, 0.0)
        self.dwa.reset_velocity()
        self.ctx.halt()


# ----------------------------------------------------------------------------- behaviours
class NavigateTo(MissionBehaviour):
    """Plan (OMPL) to a base pose and drive there (DWA); replan when the path is blocked or
    the DWA is stuck (up to ``max_replans`` times). SUCCESS at the goal, FAILURE with a
    named reason (unreachable, stuck, timeout)."""

    moves_robot = True

    def __init__(self, name: str, ctx: MissionContext, nav: Navigator,
                 target: Callable[[], tuple[np.ndarray, float | None]],
                 timeout: float = 240.0, max_replans: int = 4, search_radius: float = 0.3,
                 what: str = "goal", watcher: WatchForObjects | None = None) -> None:
        super().__init__(name, ctx)
        self.nav, self.target = nav, target
        #: Keeps looking for boxes on the way (obstacles below the lidar's plane).
        self.watcher = watcher
        self.timeout, self.max_replans = timeout, max_replans
        self.search_radius, self.what = search_radius, what

    def initialise(self) -> None:
        super().initialise()
        self.replans = 0
        self.approaches = 0
        self.nav.tight(False)
        self._target()

    def _target(self) -> None:
        """Ask for the goal: ``(xy, yaw)`` or ``(xy, yaw, final)``; a goal that is not final
        is a step towards the target, after which the target is asked for again."""
        try:
            goal = self.target()
        except ValueError as exc:
            self.plan_error = str(exc)
            return
        self.goal_xy, self.goal_yaw = goal[0], goal[1]
        self.final = bool(goal[2]) if len(goal) > 2 else True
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


class Explore(MissionBehaviour):
    """Frontier exploration on the SLAM map, then (if wanted objects are still missing) a
    camera sweep: turn once around at viewpoints spread over the known free space.

    SUCCESS when both are done (``state.explored``); RUNNING meanwhile; FAILURE only on a
    time-out. Unreachable frontiers are blacklisted and exploration goes on.
    """

    moves_robot = True

    def __init__(self, name: str, ctx: MissionContext, nav: Navigator,
                 state: IntegrationState, spin_rate: float = 0.6,
                 viewpoint_spacing: float = 1.2, progress_period: float = 15.0) -> None:
        super().__init__(name, ctx)
        self.nav, self.state = nav, state
        self.explorer = FrontierExplorer(min_cluster_size=6, reach=0.6)
        self.spin_rate, self.spacing = spin_rate, viewpoint_spacing
        self.progress_period = progress_period
        self.goal: np.ndarray | None = None
        self.viewpoints: list[np.ndarray] | None = None
        self.spinning: float | None = None
        self._spin_check = -math.inf
        self.last_progress = -math.inf
        self.timeout = ctx.scenario.timeout_s
        self.goal_time = 0.0
        #: Simulated seconds the robot may take to reach one exploration goal.
        self.goal_timeout = 60.0
        #: Drops of a frontier goal (stuck, too slow) before it is blacklisted.
        self.max_strikes = 3
        self.strikes: dict[tuple[float, float], int] = {}
        self.second_pass = False

    def initialise(self) -> None:
        super().initialise()
        self.goal = None
        self.spinning = None

    def update(self) -> Status:
        ctx, nav = self.ctx, self.nav
        self._progress()
        if self.spinning is not None:
            return self._spin()
        if self.goal is not None:
            if nav.blocked():
                ok, _ = nav.plan(self.goal, None)
                if not ok:
                    self._drop_goal("blocked")
                return Status.RUNNING
            if ctx.time - self.goal_time > self.goal_timeout:
                self._drop_goal(f"not reached in {self.goal_timeout:.0f} s")
                return Status.RUNNING
            status = nav.drive()
            if status is DwaStatus.GOAL_REACHED:
                nav.stop()
                nav.tight(False)
                if self.kind == "frontier":
                    # Reached, yet chosen again next time if the lidar cannot uncover it
                    # from there: after max_strikes visits it is blacklisted.
                    self._strike(self.goal)
                self.goal = None
                if self.viewpoints is not None:
                    self.spinning = 0.0
                    self._spin_check = -math.inf
            elif status is DwaStatus.STUCK:
                self._drop_goal(f"stuck: {nav.last_message}")
                nav.tight(True)  # the next goal with the tight tuning
            return Status.RUNNING
        # Choose the next goal: a frontier, else a viewpoint of the sweep.
        pose = ctx.base_pose
        if self.viewpoints is None:
            # The second pass also goes through gaps that only the narrow margin leaves.
            cm = nav.costmap(margin=nav.narrow_margin if self.second_pass else None)
            frontier = self.explorer.select_goal(nav.estimator.grid, cm, pose[:2])
            if frontier is not None:
                self._go(frontier.goal, "frontier")
                return Status.RUNNING
            if not self.second_pass:
                # Once, at the end: the map has grown since those goals failed, and
                # frontiers beyond a narrow gap count now.
                self.second_pass = True
                n = len(self.explorer.blacklisted)
                self.explorer = FrontierExplorer(min_cluster_size=6, reach=0.6)
                self.strikes = {}
                ctx.say(f"{self.name}: second pass with the narrow margin "
                        f"({nav.narrow_margin:.2f} m), retrying {n} blacklisted frontier "
                        "goal(s)")
                return Status.RUNNING
            ctx.say("frontier exploration complete"
                    + (f"; missing markers {self.state.missing()}" if self.state.missing()
                       else ""))
            self.viewpoints = (self._viewpoints(cm, pose) if self.state.missing() else [])
        if self.state.missing() and self.viewpoints:
            vp = self.viewpoints.pop(0)
            self._go(vp, "viewpoint")
            return Status.RUNNING
        nav.stop()
        self.state.explored = True
        self._progress(force=True)
        return Status.SUCCESS

    def _go(self, goal: np.ndarray, kind: str) -> None:
        ok, why = self.nav.plan(goal, None)
        if ok:
            self.goal = np.asarray(goal)
            self.kind = kind
            self.goal_time = self.ctx.time
        else:
            self.explorer.blacklist(goal)
            self.ctx.say(f"{self.name}: {kind} {np.round(goal, 2).tolist()} skipped ({why})")

    def _drop_goal(self, why: str) -> None:
        """Give up the current goal; a frontier is blacklisted after ``max_strikes`` drops
        near the same place (a stuck DWA or a slow approach is often passing)."""
        self.nav.stop()
        if self.goal is not None and self.kind == "frontier":
            self._strike(self.goal)
        self.ctx.say(f"{self.name}: {self.kind} {np.round(self.goal, 2).tolist()} dropped "
                     f"({why})")
        self.goal = None

    def _strike(self, goal: np.ndarray) -> None:
        key = next((k for k in self.strikes if np.linalg.norm(np.array(k) - goal)
                    < self.explorer.blacklist_radius), tuple(np.asarray(goal).tolist()))
        self.strikes[key] = self.strikes.get(key, 0) + 1
        if self.strikes[key] >= self.max_strikes:
            self.explorer.blacklist(np.asarray(goal))
            self.ctx.say(f"{self.name}: frontier {np.round(goal, 2).tolist()} blacklisted "
                         f"after {self.strikes[key]} tries")

    def _spin(self) -> Status:
        ctx = self.ctx
        assert self.spinning is not None
        self.spinning += self.spin_rate * ctx.dt
        done = self.spinning >= 2 * math.pi or not self.state.missing()
        if not done and ctx.time - self._spin_check >= self.nav.dwa_period - 1e-9:
            # The platform sweeps round behind the body: stop the sweep before the next
            # half second of turning would bring the footprint within the DWA's margin.
            self._spin_check = ctx.time
            ahead = self.nav.dwa.turn_clearance(ctx.base_pose,
                                                self.nav.estimator.scan_obstacles(),
                                                0.5 * self.spin_rate)
            # The tight margin (3 cm; the DWA's 5 cm cut the sweep at the first degree
            # where a viewpoint lies in a corridor).
            if ahead < self.nav.tight_config.safety_margin:
                ctx.say(f"{self.name}: camera sweep cut short after "
                        f"{math.degrees(self.spinning):.0f} deg (the turn would come "
                        f"{ahead:.3f} m from an obstacle)")
                done = True
        if done:
            self.spinning = None
            ctx.halt()
            return Status.RUNNING
        ctx.command_whole(np.array([0.0, self.spin_rate, 0.0, 0.0, 0.0, 0.0]))
        return Status.RUNNING

    def _viewpoints(self, cm: CostMap, pose: np.ndarray) -> list[np.ndarray]:
        """Reachable traversable points on a ``spacing`` lattice, nearest-first tour."""
        step = max(1, round(self.spacing / cm.resolution))
        comp = cm.components
        start = pose[:2]
        if not cm.is_traversable(start)[0]:  # pressed to an obstacle: its free neighbourhood
            near = cm.nearest_traversable(start, 0.5)
            start = start if near is None else near
        here = cm.cells(start)[0]
        label = comp[tuple(np.clip(here, 0, np.array(cm.shape) - 1))]
        pts = []
        for i in range(step // 2, cm.shape[0], step):
            for j in range(step // 2, cm.shape[1], step):
                window = comp[max(i - step // 2, 0): i + step // 2 + 1,
                              max(j - step // 2, 0): j + step // 2 + 1]
                cells = np.argwhere(window == label) if label else np.zeros((0, 2))
                if len(cells):
                    c = cells[len(cells) // 2] + [max(i - step // 2, 0), max(j - step // 2, 0)]
                    pts.append(cm.cell_centre(c))
        tour, cur = [], pose[:2]
        while pts:
            k = int(np.argmin([np.linalg.norm(p - cur) for p in pts]))
            cur = pts.pop(k)
            tour.append(cur)
        return tour

    def _progress(self, force: bool = False) -> None:
        ctx = self.ctx
        if not force and ctx.time - self.last_progress < self.progress_period:
            return
        self.last_progress = ctx.time
        grid = self.nav.estimator.grid
        known = float((~grid.unknown()).sum()) * grid.resolution ** 2
        st = self.state
        ctx.say(f"progress: map {known:.1f} m^2 known, {len(self.explorer.frontiers)} "
                f"frontier(s), objects found {len(st.found)}/{len(st.wanted)}, placed "
                f"{len(st.placed)}/{len(st.wanted)}, SLAM loop closures "
                f"{len(self.nav.estimator.slam.loop_closures)}")


class WatchForObjects(MissionBehaviour):
    """Look for wanted markers in camera images every ``period`` s while the robot explores
    (skipping images while the base has not moved ``min_travel`` or turned ``min_turn``
    since the last one: the view is the same).

    SUCCESS (``state.current`` set) as soon as a wanted id that is not placed is known;
    RUNNING otherwise. Ignores (and reports once) other ids. FAILURE if the robot has no
    camera.
    """

    records_subtask = False

    def __init__(self, name: str, ctx: MissionContext, nav: Navigator,
                 state: IntegrationState, marker_size: float, object_size: tuple[float, ...],
                 max_range: float, period: float) -> None:
        super().__init__(name, ctx)
        self.nav, self.state = nav, state
        self.marker_size, self.object_size = marker_size, tuple(object_size)
        self.max_range, self.period = max_range, period
        self.detector = None
        self.last = -math.inf
        self.last_pose: np.ndarray | None = None
        #: A new image only once the base moved this far (m) or turned this much (rad)
        #: since the last one (rendering is the costly part of a simulated camera).
        self.min_travel, self.min_turn = 0.15, 0.2

    def setup(self, **kwargs: object) -> None:
        from taskprio.perception import MarkerDetector

        try:
            camera = self.ctx.robot.camera_info()
        except NotAvailableError:
            return
        self.detector = MarkerDetector(camera, self.marker_size)

    def update(self) -> Status:
        st = self.state
        if self.detector is None:
            return self.failure(f"cannot look for markers: {type(self.ctx.robot).__name__} has "
                                "no camera (use MuJoCo, or kinematic_camera = true)")
        waiting = st.waiting()
        if waiting:
            st.current = waiting[0]
            return Status.SUCCESS
        self.look()
        waiting = st.waiting()
        if waiting:
            st.current = waiting[0]
            return Status.SUCCESS
        return Status.RUNNING

    def look(self) -> None:
        """Take an image (every ``period`` s, once the base moved or turned enough) and
        note what it shows: wanted objects found, other ids as obstacles. Also called while
        the robot drives to a pick or place (a box below the lidar's plane that no image
        showed yet is invisible to the planner and the DWA)."""
        if self.detector is None or self.ctx.time - self.last < self.period - 1e-9:
            return
        st = self.state
        pose = self.ctx.base_pose
        if self.last_pose is not None:
            moved = pose - self.last_pose
            if (math.hypot(moved[0], moved[1]) < self.min_travel
                    and abs(math.remainder(moved[2], 2 * math.pi)) < self.min_turn):
                return  # the same view as the last image: no new render
        self.last = self.ctx.time
        self.last_pose = pose.copy()
        for marker_id, top in detect_objects(self.ctx, self.detector, self.object_size,
                                             self.max_range):
            if marker_id not in st.wanted:
                # Not fetched, but still a box on the floor below the lidar's plane.
                self.nav.set_object(f"other {marker_id}", top[:2])
                if marker_id not in st.ignored:
                    st.ignored.add(marker_id)
                    self.ctx.say(f"{self.name}: ignoring marker id {marker_id} (not wanted)")
                    self.ctx.extra_summary.setdefault("ignored_marker_ids", []).append(marker_id)
                continue
            if marker_id in st.placed or marker_id in st.found:
                continue
            st.found[marker_id] = top
            self.nav.set_object(f"object {marker_id}", top[:2])
            self.ctx.say(f"{self.name}: found marker {marker_id}, object top at "
                         f"{np.round(top, 3).tolist()}")


def detect_objects(ctx: MissionContext, detector: Any, size: tuple[float, ...],
                   max_range: float) -> list[tuple[int, np.ndarray]]:
    """``(marker id, object top centre in the world)`` for every marker seen in one image
    within ``max_range``; the object centre is half its depth behind the marked side face
    (ArUco_Offset). Markers not on a side face are skipped."""
    from taskprio.perception import marker_in_world

    out = []
    for d in detector.detect(ctx.robot.camera_image()):
        pose = marker_in_world(d, detector.camera, ctx.base_pose)
        if ctx.detection_sink is not None:
            ctx.detection_sink(ctx.time, d.marker_id, pose, d.distance)
        if d.distance > max_range:
            continue
        normal = pose[:3, 2].copy()
        normal[2] = 0.0
        n = float(np.linalg.norm(normal))
        if n < 0.5:
            continue
        centre = pose[:3, 3] - normal / n * (size[0] / 2)
        out.append((int(d.marker_id), centre - np.array([0.0, 0.0, size[2] / 2])))
    return out


class DetectAgain(MissionBehaviour):
    """From the pick vicinity: detect the current object's marker again (turning a little
    to each side if it is not in view) and update its top centre. FAILURE after
    ``timeout`` s without seeing it."""

    moves_robot = True

    def __init__(self, name: str, ctx: MissionContext, nav: Navigator,
                 state: IntegrationState, watcher: WatchForObjects, timeout: float = 20.0,
                 turn_rate: float = 0.4) -> None:
        super().__init__(name, ctx)
        self.nav, self.state, self.watcher = nav, state, watcher
        self.timeout, self.turn_rate = timeout, turn_rate

    def initialise(self) -> None:
        super().initialise()
        self.last = -math.inf
        self.turned = 0.0

    def update(self) -> Status:
        ctx, st, w = self.ctx, self.state, self.watcher
        if w.detector is None:
            return self.failure("no camera")
        if ctx.time - self.start_time > self.timeout:
            ctx.halt()
            return self.failure(f"marker {st.current} not seen again within {self.timeout:.0f} s")
        if ctx.time - self.last >= w.period * 0.4:
            self.last = ctx.time
            ctx.halt()
            for marker_id, top in detect_objects(ctx, w.detector, w.object_size, w.max_range):
                if marker_id == st.current:
                    moved = float(np.linalg.norm(top[:2] - st.found[marker_id][:2]))
                    st.found[marker_id] = top
                    self.nav.set_object(f"object {marker_id}", top[:2])
                    ctx.say(f"{self.name}: marker {marker_id} object top at "
                            f"{np.round(top, 3).tolist()} ({moved * 100:.1f} cm from the first "
                            "estimate)")
                    if ctx.robot.is_simulated:
                        _record_detection_error(ctx, marker_id, top)
                    return Status.SUCCESS
        # Not seen: sweep +-0.6 rad around the facing direction.
        phase = (self.turned // 1.2) % 2
        rate = self.turn_rate if phase == 0 else -self.turn_rate
        self.turned += self.turn_rate * ctx.dt
        ctx.command_whole(np.array([0.0, rate, 0.0, 0.0, 0.0, 0.0]))
        return Status.RUNNING


def _true_box(ctx: MissionContext, marker_id: int) -> Any:
    for b in ctx.scenario.world.boxes:
        if b.marker_id == marker_id:
            return b
    return None


def _record_detection_error(ctx: MissionContext, marker_id: int, top: np.ndarray) -> None:
    box = _true_box(ctx, marker_id)
    if box is None:
        return
    true_top = ctx.robot.object_position(box.name) - np.array([0.0, 0.0, box.size[2] / 2])
    errors = ctx.extra_summary.setdefault("detection_error_m", {})
    errors[str(marker_id)] = round(float(np.linalg.norm(top - true_top)), 4)
    # The same, split: the camera's own error (object in the base frame) and the SLAM
    # pose's position error at that moment.
    est, true = ctx.base_pose, ctx.robot.ground_truth_pose()
    rel_est = _to_base(est, top[:2])
    rel_true = _to_base(true, true_top[:2])
    ctx.extra_summary.setdefault("detection_camera_error_m", {})[str(marker_id)] = round(
        float(np.linalg.norm(rel_est - rel_true)), 4)
    ctx.extra_summary.setdefault("slam_error_at_detection_m", {})[str(marker_id)] = round(
        float(np.linalg.norm(est[:2] - true[:2])), 4)


def _to_base(pose: np.ndarray, xy: np.ndarray) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d = np.asarray(xy, dtype=float) - pose[:2]
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])


class _Bookkeeping(MissionBehaviour):
    """A step of mission I that updates its navigator and object state (no motion, no
    sub-task record)."""

    records_subtask = False

    def __init__(self, name: str, ctx: MissionContext, nav: Navigator,
                 state: IntegrationState) -> None:
        super().__init__(name, ctx)
        self.nav, self.state = nav, state


class Relocalise(_Bookkeeping):
    """Standing still before a precise manoeuvre (the place): re-localise the SLAM pose
    against the map of earlier visits (:meth:`SlamEstimator.relocalise`), so the drift
    gathered since the last loop closure does not go into where the object is put. Always
    SUCCESS (with nothing near to match against, the pose stands); what it did is reported
    and, per object, written to ``relocalised_m`` in the summary."""

    def update(self) -> Status:
        self.nav.stop()
        accepted, moved = self.nav.estimator.relocalise()
        key = str(self.state.current)
        self.ctx.extra_summary.setdefault("relocalised_m", {})[key] = round(moved, 4)
        self.ctx.say(f"{self.name}: {accepted} match(es) against earlier keyframes, pose "
                     f"moved {moved * 100:.1f} cm")
        return Status.SUCCESS


class MarkPlaced(_Bookkeeping):
    """Record that the current object is placed (a known obstacle at its place from now
    on) and report the placement error on a simulator."""

    def update(self) -> Status:
        st, ctx = self.state, self.ctx
        k = st.current
        assert k is not None
        place = st.places[k]
        st.placed[k] = place
        self.nav.set_object(f"object {k}", None)
        self.nav.set_object(f"placed {k}", place)
        st.current = None
        ctx.extra_summary["objects_placed"] = len(st.placed)
        box = _true_box(ctx, k)
        if ctx.robot.is_simulated and box is not None:
            err = float(np.linalg.norm(ctx.robot.object_position(box.name)[:2] - place))
            ctx.extra_summary.setdefault("placed_error_m", {})[str(k)] = round(err, 4)
            slam_err = float(np.linalg.norm(ctx.base_pose[:2] - ctx.robot.ground_truth_pose()[:2]))
            ctx.extra_summary.setdefault("slam_error_at_place_m", {})[str(k)] = round(
                slam_err, 4)
            ctx.say(f"marker {k} placed {err * 100:.1f} cm from its place location")
        return Status.SUCCESS


class AllPlaced(MissionBehaviour):
    """SUCCESS when every wanted object that was found is placed and (``require_all``) every
    wanted id was found; FAILURE naming the missing ones otherwise. On a simulator the
    ground truth judges too: every placed object must lie within ``tolerance`` (m,
    horizontally) of its place location."""

    records_subtask = False

    def __init__(self, name: str, ctx: MissionContext, state: IntegrationState,
                 require_all: bool, tolerance: float = math.inf) -> None:
        super().__init__(name, ctx)
        self.state, self.require_all = state, require_all
        self.tolerance = float(tolerance)

    def update(self) -> Status:
        st = self.state
        if st.waiting():
            return self.failure(f"objects found but not placed: markers {st.waiting()}")
        if self.require_all and st.missing():
            return self.failure(f"area explored but objects never found: markers "
                                f"{st.missing()}")
        if self.ctx.robot.is_simulated:
            off = []
            for k, place in st.placed.items():
                box = _true_box(self.ctx, k)
                if box is None:
                    continue
                err = float(np.linalg.norm(self.ctx.robot.object_position(box.name)[:2]
                                           - place))
                if err > self.tolerance:
                    off.append(f"marker {k} {err * 100:.1f} cm")
            if off:
                return self.failure(f"objects placed off their place locations (tolerance "
                                    f"{self.tolerance * 100:.1f} cm): {', '.join(off)}")
        return Status.SUCCESS


class RepeatUntil(py_trees.decorators.Decorator):
    """Tick the child again after each SUCCESS until ``done()``; FAILURE passes through."""

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour,
                 done: Callable[[], bool]) -> None:
        super().__init__(name=name, child=child)
        self.done = done

    def update(self) -> Status:
        s = self.decorated.status
        if s == Status.SUCCESS:
            if self.done():
                return Status.SUCCESS
            self.decorated.stop(Status.INVALID)
            return Status.RUNNING
        return s


class IfCurrent(MissionBehaviour):
    """SUCCESS when no object is waiting to be fetched (so the selector skips Fetch)."""

    records_subtask = False

    def __init__(self, name: str, ctx: MissionContext, state: IntegrationState) -> None:
        super().__init__(name, ctx)
        self.state = state

    def update(self) -> Status:
        return Status.SUCCESS if self.state.current is None else Status.FAILURE


# ----------------------------------------------------------------------------- tree
def task_i(ctx: MissionContext) -> py_trees.behaviour.Behaviour:
    """The tree of mission I (see the module docstring), built from the shared subtrees
    (:mod:`~taskprio.missions.subtrees`: explore-and-detect, pick in the obstacle scope,
    carry on the platform and place)."""
    t = ctx.scenario.targets
    p = ctx.robot.params
    estimator = SlamEstimator(ctx.robot, p, ctx.scenario.world.start_pose,
                              map_size=t["map_size"])
    estimator.update(ctx.robot.wheel_joint_positions(), ctx.robot.time)
    ctx.dead_reckoning = estimator  # type: ignore[assignment]  # same interface, SLAM pose
    size = tuple(t["object_size"])
    state = IntegrationState(list(t["marker_ids"]),
                             {i: np.array(pl) for i, pl in zip(t["marker_ids"], t["places"],
                                                                strict=True)})
    ctx.extra_summary["objects_total"] = len(state.wanted)
    ctx.extra_summary["objects_placed"] = 0
    nav = Navigator(ctx, estimator, object_radius=0.5 * math.hypot(size[0], size[1]) + 0.02)
    watcher = WatchForObjects("Watch for wanted markers", ctx, nav, state, t["marker_size"],
                              size, t["detection_range"], t["detection_period"])
    clearance = t["clearance"]

    def current_top() -> np.ndarray:
        assert state.current is not None
        return state.found[state.current]

    def standoff(target: Callable[[], np.ndarray], distance: float) -> Callable[[], tuple]:
        """A base pose facing the target, ``distance`` from it (or farther, up to 1.4 m,
        where the map is not known well enough yet), traversable, reachable, and with a
        clear straight line to it (the whole-robot controller drives that last stretch)."""
        def make() -> tuple[np.ndarray, float]:
            xy = np.asarray(target(), dtype=float)[:2]
            optimistic = nav.costmap(unknown_is_free=True)
            # The normal margin first; the narrow one where only it leaves a way.
            for margin in (nav.margin, nav.narrow_margin):
                here = ctx.base_pose[:2]
                cm = nav.costmap(margin=margin)
                if not cm.is_traversable(here)[0]:  # pressed to an obstacle: where it can go
                    near = cm.nearest_traversable(here, 0.3)
                    here = here if near is None else near
                base_angle = math.atan2(here[1] - xy[1], here[0] - xy[0])
                for dist in np.arange(distance, 1.41, 0.2):
                    for k in range(12):
                        a = base_angle + (k + 1) // 2 * (1 if k % 2 else -1) * math.pi / 6
                        cand = xy + dist * np.array([math.cos(a), math.sin(a)])
                        if not (cm.is_traversable(cand)[0] and cm.connected(here, cand)):
                            continue
                        # Clear line to within 0.35 m of the target.
                        n = max(int((dist - 0.35) / 0.05), 1)
                        line = cand + (xy - cand) * (np.arange(n + 1)[:, None] / n) * (
                            (dist - 0.35) / dist)
                        # Unknown cells around the object (its lidar shadow) do not count.
                        clear = optimistic.clearance(line) >= p.body_radius + 0.04
                        if clear.all():
                            d = xy - cand
                            return cand, math.atan2(d[1], d[0]), True
            # Not enough of the map known near the target yet: get as close as the map
            # allows (the lidar then fills it in) and try again from there.
            reachable = cm.traversable & (cm.components == cm.components[
                tuple(cm.cells(here)[0])])
            cells = np.argwhere(reachable)
            if len(cells) == 0:
                raise ValueError(f"no reachable free space towards {np.round(xy, 2).tolist()}")
            centres = cm.origin + (cells + 0.5) * cm.resolution
            gap = np.linalg.norm(centres - xy, axis=1)
            # Closest by the way there over the optimistic map (unknown space free), not
            # in a straight line: a target behind a wall is reached round its end.
            seed = optimistic.nearest_traversable(xy, 0.6)
            if seed is not None:
                way = optimistic.path_distance(seed)[cells[:, 0], cells[:, 1]]
                if np.isfinite(way).any():
                    gap = np.where(np.isfinite(way), np.maximum(way, gap), np.inf)
            best = centres[int(np.argmin(np.where(gap >= distance, gap, np.inf)))]
            if np.linalg.norm(best - here) < 0.2:
                raise ValueError(f"no free spot within 1.4 m of {np.round(xy, 2).tolist()} "
                                 "with a clear line to it")
            d = xy - best
            return best, math.atan2(d[1], d[0]), False
        return make

    def place_xy() -> np.ndarray:
        assert state.current is not None
        return state.places[state.current]

    platform = PlatformHeights(ctx, size[2], clearance, t["place_clearance"])
    floor = floor_heights(size[2], clearance, t["place_clearance"])
    fetch = [
        NavigateTo("Go to pick vicinity", ctx, nav,
                   standoff(current_top, t["vicinity_distance"]), what="pick vicinity",
                   watcher=watcher),
        AdjustEE("Arm out of camera view", ctx),
        DetectAgain("Detect_ArUco (close)", ctx, nav, state, watcher),
        *pick(ctx, current_top, "whole", clearance, obstacle=lambda: current_top()[:2]),
        _Forget("Forget picked object", ctx, nav, state),
        *carry_and_place(ctx, platform, place_xy, floor, go_to_place=[
            NavigateTo("Go to place vicinity", ctx, nav,
                       standoff(place_xy, t["place_distance"]), what="place location"),
            Relocalise("Re-localise against the map", ctx, nav, state),
        ], after_placing=[AdjustEE("Arm home after placing", ctx)]),
        MarkPlaced("Mark placed", ctx, nav, state),
    ]
    cycle = explore_then_fetch(Explore("Explore", ctx, nav, state), watcher,
                               IfCurrent("No object waiting", ctx, state), fetch)
    root = _MissionRoot("Task I", ctx, nav, estimator, state, t["wall_timeout_s"], children=[
        AdjustEE("Adjust_EE", ctx),
        RepeatUntil("Repeat until explored", cycle,
                    lambda: state.explored and state.current is None and not state.waiting()),
        AllPlaced("Every wanted object placed", ctx, state, t["require_all"],
                  t["place_tolerance"]),
    ])
    from .nav_markers import attach

    attach(root, ctx, nav, state)  # frontier and detection markers in the MCAP log
    ctx.integration = (nav, estimator, state)  # type: ignore[attr-defined]

    def write_map(run_dir: Any) -> None:
        from .integration_metrics import draw_map

        draw_map(run_dir / "map.png", ctx, estimator, state)

    ctx.run_dir_hooks = [write_map]  # type: ignore[attr-defined]  # called by the runner
    return root


class _Forget(_Bookkeeping):
    """The picked object is no longer an obstacle on the floor."""

    def update(self) -> Status:
        self.nav.set_object(f"object {self.state.current}", None)
        return Status.SUCCESS


class _NavTopics:
    """Mission I's own MCAP topics: the SLAM map (nav_msgs/OccupancyGrid, cropped to the
    known part, every ``map_period`` s), the SLAM pose and path, the latest plan
    (nav_msgs/Path) and the lidar scans SLAM used (sensor_msgs/LaserScan)."""

    def __init__(self, ctx: MissionContext, nav: Navigator, estimator: SlamEstimator,
                 map_period: float = 10.0, pose_period: float = 0.5) -> None:
        self.ctx, self.nav, self.estimator = ctx, nav, estimator
        self.map_period, self.pose_period = map_period, pose_period
        self._last_map = self._last_pose = -math.inf
        self._scan: object = None
        self._path: object = None

    def log(self, force: bool = False) -> None:
        from taskprio.logging import topics

        log = getattr(self.ctx, "run_logger", None)
        if log is None or log.closed:
            return
        t, est = self.ctx.time, self.estimator
        if est.scan is not None and est.scan is not self._scan:
            self._scan = sc = est.scan
            log.laser_scan(t, topics.LIDAR, sc.angle_min, sc.angle_increment, sc.ranges,
                           sc.range_min, sc.range_max)
        if self.nav.path is not self._path and len(self.nav.path):
            self._path = self.nav.path
            log.write(t, topics.PLANNED_PATH, "nav_msgs/Path", _path_msg(t, self.nav.path))
        if force or t - self._last_pose >= self.pose_period:
            self._last_pose = t
            pose = est.pose
            log.pose(t, topics.SLAM_POSE, (pose[0], pose[1], 0.0), pose[2])
        if force or t - self._last_map >= self.map_period:
            self._last_map = t
            if est.slam_path:
                xy = np.array(est.slam_path)[:, 1:4]
                log.write(t, topics.SLAM_PATH, "nav_msgs/Path", _path_msg(t, xy))
            log.write(t, topics.SLAM_MAP, "nav_msgs/OccupancyGrid", _grid_msg(t, est.grid))


def _stamp(t: float) -> dict[str, int]:
    ns = round(t * 1e9)
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _pose_msg(x: float, y: float, yaw: float = 0.0) -> dict[str, Any]:
    return {"position": {"x": float(x), "y": float(y), "z": 0.0},
            "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2),
                            "w": math.cos(yaw / 2)}}


def _path_msg(t: float, pts: np.ndarray) -> dict[str, Any]:
    """nav_msgs/Path of ``n x 2`` (or ``n x 3`` with yaw) points in the world frame."""
    from taskprio.logging import topics

    header = {"stamp": _stamp(t), "frame_id": topics.WORLD_FRAME}
    return {"header": header, "poses": [
        {"header": header, "pose": _pose_msg(p[0], p[1], p[2] if len(p) > 2 else 0.0)}
        for p in np.asarray(pts, dtype=float)]}


def _grid_msg(t: float, grid: Any) -> dict[str, Any]:
    """nav_msgs/OccupancyGrid of the known part of ``grid`` (0-100, -1 unknown). The grid's
    rows run along x, so the message (row-major in y) is its transpose."""
    from taskprio.logging import topics

    known = np.argwhere(~grid.unknown())
    lo, hi = (known.min(axis=0), known.max(axis=0) + 1) if len(known) else (
        np.zeros(2, int), np.ones(2, int))
    lo_odds = grid.log_odds[lo[0]:hi[0], lo[1]:hi[1]]
    prob = np.rint(100.0 / (1.0 + np.exp(-lo_odds))).astype(np.int8)
    prob[grid.unknown()[lo[0]:hi[0], lo[1]:hi[1]]] = -1
    origin = grid.origin + lo * grid.resolution
    return {"header": {"stamp": _stamp(t), "frame_id": topics.WORLD_FRAME},
            "info": {"map_load_time": _stamp(t), "resolution": float(grid.resolution),
                     "width": int(hi[0] - lo[0]), "height": int(hi[1] - lo[1]),
                     "origin": _pose_msg(origin[0], origin[1])},
            "data": prob.T.ravel().tolist()}


class _MissionRoot(Seq):
    """The root sequence of mission I: it fails the mission with a named reason once
    ``wall_timeout_s`` seconds of wall-clock time have gone by (the runner's ``timeout_s``
    bounds simulated time; this bounds a run that is slower than expected), and writes the
    mission's figures into the summary whenever it ends (success, failure, time-out or
    interruption)."""

    def __init__(self, name: str, ctx: MissionContext, nav: Navigator,
                 estimator: SlamEstimator, state: IntegrationState, wall_timeout: float,
                 children: list[py_trees.behaviour.Behaviour]) -> None:
        super().__init__(name, memory=True, children=children)
        self.ctx, self.nav, self.estimator, self.state = ctx, nav, estimator, state
        self.wall_timeout = float(wall_timeout)
        self.wall_start: float | None = None
        self.topics = _NavTopics(ctx, nav, estimator)

    def tick(self):  # type: ignore[no-untyped-def]
        import time

        now = time.monotonic()
        if self.wall_start is None:
            self.wall_start = now
        if now - self.wall_start > self.wall_timeout:
            self.nav.stop()
            self.ctx.fail(f"mission timed out after {self.wall_timeout:.0f} s of wall-clock "
                          f"time (at {self.ctx.time:.0f} s simulated)")
            self.stop(Status.FAILURE)
            yield self
            return
        self.topics.log()
        yield from super().tick()

    def terminate(self, new_status: Status) -> None:
        super().terminate(new_status)
        with contextlib.suppress(Exception):  # the log may be closed already
            self.topics.log(force=True)
        from .integration_metrics import report

        try:
            report(self.ctx, self.nav, self.estimator, self.state)
        except Exception as exc:  # never hide the mission's own outcome
            self.ctx.say(f"mission I figures not computed: {type(exc).__name__}: {exc}")
