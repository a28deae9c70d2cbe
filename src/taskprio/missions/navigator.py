"""Mission I's navigation: global planning (OMPL) over the SLAM cost map and DWA driving
(:class:`Navigator`), and the go-to behaviour built on it (:class:`NavigateTo`)."""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from py_trees.common import Status

from taskprio.navigation import (
    CostMap,
    DwaStatus,
    DynamicWindow,
    PathPlanner,
    path_blocked,
)

from .behaviours import MissionBehaviour
from .context import MissionContext
from .slam_estimator import SlamEstimator

if TYPE_CHECKING:
    from .exploration import WatchForObjects

__all__ = ["NavigateTo", "Navigator"]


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
