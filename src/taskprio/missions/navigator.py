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
    DwaConfig,
    DwaStatus,
    DynamicWindow,
    PathPlanner,
    path_blocked,
)
from taskprio.navigation.footprint import Footprint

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
        self.normal_config = self.dwa.config
        #: Clearances of planned paths from the map's walls beyond the body, m, the
        #: comfortable one first: a planner query keeps the first that leaves a path and
        #: relaxes step by step to the last (a gap between furniture and a wall or a post
        #: that the base fits through). 10 cm left the body 2-4 cm from a block's corner
        #: with 8 cm, 12 cm made the robot drive 60 % farther.
        self.margins: tuple[float, ...] = (0.10, 0.075, 0.05)
        #: The DWA's hard margin from the scan on a path of the last (narrowest) margin
        #: and after it got stuck, m; on comfortable paths it keeps
        #: ``normal_config.safety_margin`` (5 cm). Nothing ever comes closer.
        self.hard_margin = 0.03
        self.object_radius = float(object_radius)
        #: Margin of the current path (its blocked check and the DWA's margins follow it).
        self.path_margin = self.margin
        self._relaxed = False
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
        #: The way the base came (SLAM poses every 5 cm, newest last): the named recovery
        #: :meth:`back_out` reverses along it when the base is boxed in.
        self.trail: list[np.ndarray] = []
        self.trail_length = 300
        #: Backing out when boxed in: speed (m/s), the farthest (m), times per path, and
        #: the room to turn in place it backs out to (clearance of a full turn, m: more
        #: than the DWA's margins, since it moves a little as it turns).
        self.backoff_speed, self.backoff_distance, self.max_backoffs = 0.1, 2.5, 2
        self.room_margin = 0.08
        #: :meth:`guard`: the footprint's least clearance from the scan in whole-robot
        #: motions (m) and how far ahead their base command is checked (s).
        self.guard_margin, self.guard_horizon = 0.015, 0.3
        self._guarding = False
        self._lidar_held = False
        self._backoffs = 0
        self._query: tuple[np.ndarray, float | None, float] | None = None
        self._backing: list[np.ndarray] | None = None
        self._backed = 0.0
        self._last_back: np.ndarray | None = None
        self._dwa_margin(self.margin)

    # ------------------------------------------------------------------ margins
    @property
    def margin(self) -> float:
        """The comfortable path margin (the first of :attr:`margins`), m."""
        return self.margins[0]

    @property
    def narrow_margin(self) -> float:
        """The hard minimum path margin (the last of :attr:`margins`), m."""
        return self.margins[-1]

    def dwa_config(self, path_margin: float, relaxed: bool = False) -> DwaConfig:
        """The DWA's tuning on a path of ``path_margin``: it prefers that clearance
        (comfort margin) and never admits less than the hard margin: the normal 5 cm, or
        :attr:`hard_margin` on a path of the narrowest margin or ``relaxed`` (after it got
        stuck), where the comfort term is off too."""
        cfg = self.normal_config
        if relaxed:
            return dataclasses.replace(cfg, safety_margin=self.hard_margin,
                                       comfort_margin=max(path_margin, self.hard_margin + 0.01),
                                       weight_comfort=0.0)
        hard = cfg.safety_margin if path_margin > self.narrow_margin + 1e-9 else self.hard_margin
        return dataclasses.replace(cfg, safety_margin=hard,
                                   comfort_margin=max(min(path_margin, cfg.comfort_margin),
                                                      hard + 0.01))

    def _dwa_margin(self, path_margin: float) -> None:
        self.path_margin = float(path_margin)
        self.dwa.config = self.dwa_config(self.path_margin, self._relaxed)

    def tight(self, on: bool) -> None:
        """Relax the DWA to the hard margin (after it got stuck), or back to the margins
        of the current path."""
        self._relaxed = bool(on)
        self._dwa_margin(self.path_margin)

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

    def standoff(self, target_xy: np.ndarray, distance: float
                 ) -> tuple[np.ndarray, float, bool]:
        """``(base_xy, heading, final)``: where the base stands to work on ``target_xy``
        (pick or place with the whole robot), facing it ``distance`` from it (or farther,
        up to 1.4 m, where the map is not known well enough yet): traversable, reachable,
        with a clear straight line to within 0.35 m of the target (the whole-robot motion
        drives that stretch), the side facing the robot first.

        Wall-aware: a pose is preferred where the base has room to turn in place both
        there and where the whole-robot motion leaves it (the home cup reach from the
        target along the same line), so that it can turn and leave afterwards (in a dead
        end under 1 m wide, not facing its end wall). Only where no side leaves that room
        does any clear side do (the base then backs out the way it came, :meth:`back_out`).
        ``final`` is ``False`` for a step towards a target whose surroundings the map does
        not know yet (get as close as the map allows, the lidar fills it in, ask again).

        Raises:
            ValueError: no reachable free space towards the target.
        """
        from .navigate import home_ee_offset

        ctx, p = self.ctx, self.ctx.robot.params
        xy = np.asarray(target_xy, dtype=float)[:2]
        reach = float(np.hypot(*home_ee_offset(ctx)))
        turn = Footprint(p).turn_radius + self.hard_margin + 0.5 * self.estimator.grid.resolution
        optimistic = self.costmap(unknown_is_free=True)
        for need_room in (True, False):
            # The comfortable margin first; a narrower one where only it leaves a way.
            for margin in self.margins:
                here = ctx.base_pose[:2]
                cm = self.costmap(margin=margin)
                if not cm.is_traversable(here)[0]:  # pressed to an obstacle: where it can go
                    near = cm.nearest_traversable(here, 0.3)
                    here = here if near is None else near
                base_angle = math.atan2(here[1] - xy[1], here[0] - xy[0])
                for dist in np.arange(distance, 1.41, 0.2):
                    for k in range(12):
                        a = base_angle + (k + 1) // 2 * (1 if k % 2 else -1) * math.pi / 6
                        u = np.array([math.cos(a), math.sin(a)])
                        cand = xy + dist * u
                        if not (cm.is_traversable(cand)[0] and cm.connected(here, cand)):
                            continue
                        if need_room and not (cm.clearance(np.vstack(
                                [cand, xy + min(reach, dist) * u])) >= turn).all():
                            continue
                        # Clear line to within 0.35 m of the target.
                        n = max(int((dist - 0.35) / 0.05), 1)
                        line = cand + (xy - cand) * (np.arange(n + 1)[:, None] / n) * (
                            (dist - 0.35) / dist)
                        # Unknown cells around the object (its lidar shadow) do not count.
                        if (optimistic.clearance(line) >= p.body_radius + 0.04).all():
                            return cand, math.atan2(-u[1], -u[0]), True
        # Not enough of the map known near the target yet: get as close as the map allows
        # (the lidar then fills it in) and try again from there.
        reachable = cm.region(here)
        cells = np.argwhere(reachable)
        if len(cells) == 0:
            raise ValueError(f"no reachable free space towards {np.round(xy, 2).tolist()}")
        centres = cm.origin + (cells + 0.5) * cm.resolution
        gap = np.linalg.norm(centres - xy, axis=1)
        # Closest by the way there over the optimistic map (unknown space free), not in a
        # straight line: a target behind a wall is reached round its end.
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

    def plan(self, goal_xy: np.ndarray, goal_yaw: float | None,
             search_radius: float = 0.0) -> tuple[bool, str]:
        """Plan from the SLAM pose to ``goal_xy`` (or the nearest traversable point within
        ``search_radius``); on success the DWA follows the new path. The path keeps the
        first of :attr:`margins` that leaves one (the comfortable margin, relaxed step by
        step to the hard minimum); the DWA's margins follow the path's."""
        self._record_trail(self.ctx.base_pose)
        self._query = (np.asarray(goal_xy, dtype=float)[:2].copy(), goal_yaw, search_radius)
        first = ""
        for margin in self.margins:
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
        self._last_back = None
        self._dwa_margin(margin)
        self.path_map_version = self.estimator.map_version
        self.dwa.set_path(path, goal_yaw)
        self.dwa.reset_velocity(*self.estimator.velocity)
        self._last_dwa = -math.inf
        return True, ""

    def blocked(self) -> bool:
        """Whether the map changed under the rest of the path so that it is now blocked
        (never while backing out: that plans again from where it gets out)."""
        if (self.estimator.map_version == self.path_map_version or len(self.path) == 0
                or self._backing is not None):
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
        """One control tick: a new DWA command every ``dwa_period``, held in between.
        When the DWA is stuck with no room to turn in place (boxed in), the base backs
        out along its trail first (:meth:`back_out`) and the DWA takes over again."""
        ctx = self.ctx
        pose = ctx.base_pose
        if self._last_pose is not None:
            self.distance += float(np.linalg.norm(pose[:2] - self._last_pose[:2]))
        self._last_pose = pose
        if self._backing is None:
            self._record_trail(pose)
        status = DwaStatus.MOVING
        if self.lidar_holding():  # driving blind: hold still until scans come back
            self._command = (0.0, 0.0)
            self.dwa.reset_velocity()
        elif ctx.time - self._last_dwa >= self.dwa_period - 1e-9:
            self._last_dwa = ctx.time
            obstacles = self.obstacles()
            if self._backing is not None:
                self._back_step(pose, obstacles)
            else:
                cmd = self.dwa.step(pose, obstacles)
                self._command = (cmd.v, cmd.w)
                status = cmd.status
                self.last_message = cmd.message
                if (status is DwaStatus.STUCK and self.boxed_in(pose, obstacles)
                        and self.back_out(pose, obstacles)):
                    status = DwaStatus.MOVING
        ctx.command_whole(np.array([self._command[0], self._command[1], 0.0, 0.0, 0.0, 0.0]))
        return status

    def guard(self, zeta: np.ndarray) -> np.ndarray:
        """``zeta`` of a whole-robot motion (pick, place, turns: the task-priority
        controller, whose obstacle task keeps the base off the object and the place but
        knows no walls), with the base stopped (``v = w = 0``, the arm's rates kept) when
        the next :attr:`guard_horizon` s of its arc would bring the footprint closer than
        :attr:`guard_margin` to what the lidar sees and closer than it is now. The arm
        then reaches as far as it can, or the motion times out with a named failure:
        never a wall touched. The ``ctx.base_guard`` of mission I."""
        v, w = float(zeta[0]), float(zeta[1])
        if v == 0.0 and w == 0.0:
            return zeta
        if self.lidar_holding():  # no usable scan: the base holds, the arm goes on
            out = np.array(zeta, dtype=float)
            out[:2] = 0.0
            return out
        pose = self.ctx.base_pose
        scan = self.estimator.scan_obstacles()
        ahead = self.dwa.arc_clearance(pose, scan, v, w, self.guard_horizon, steps=6)
        if ahead >= self.guard_margin:
            self._guarding = False
            return zeta
        now = self.dwa.turn_clearance(pose, scan, 0.0)
        if ahead >= now - 1e-3:  # moving away from it
            return zeta
        if not self._guarding:
            self._guarding = True
            self.ctx.say(f"base stopped short of an obstacle: {ahead * 100:.1f} cm ahead "
                         f"({now * 100:.1f} cm now); the arm goes on alone")
        out = np.array(zeta, dtype=float)
        out[:2] = 0.0
        return out

    def lidar_holding(self) -> bool:
        """Whether the estimator has had no usable lidar scan for a while
        (:attr:`SlamEstimator.lidar_holding`): the base must not move (said once)."""
        holding = bool(getattr(self.estimator, "lidar_holding", False))
        if holding and not self._lidar_held:
            self.ctx.say(f"base held: no usable lidar scan "
                         f"({self.estimator.scan_problem or 'none came'})")
        self._lidar_held = holding
        return holding

    def obstacles(self) -> np.ndarray:
        """What the DWA keeps clear of: the latest scan and the known objects' rims (map
        frame, n x 2)."""
        obstacles = self.estimator.scan_obstacles()
        extra = [xy + self.object_radius * np.array([math.cos(a), math.sin(a)])
                 for xy in self.objects.values() for a in np.linspace(0, 2 * np.pi, 12)]
        if extra:
            obstacles = np.vstack([obstacles, np.array(extra)])
        return obstacles

    # ------------------------------------------------------------------ boxed in
    def _record_trail(self, pose: np.ndarray) -> None:
        xy = np.asarray(pose, dtype=float)[:2]
        if not self.trail or float(np.linalg.norm(xy - self.trail[-1])) >= 0.05:
            self.trail.append(xy.copy())
            del self.trail[:-self.trail_length]

    def turn_room(self, pose: np.ndarray, obstacles: np.ndarray) -> float:
        """Smallest clearance of the footprint from ``obstacles`` over a full turn in
        place at ``pose``, m (the platform sweeps round behind the body)."""
        return self.dwa.turn_clearance(pose, obstacles, 2 * math.pi, step=0.1)

    def boxed_in(self, pose: np.ndarray, obstacles: np.ndarray) -> bool:
        """Whether the base cannot turn in place by a full turn without coming closer than
        the hard margin (facing a wall in a dead end, a narrow corridor)."""
        return self.turn_room(pose, obstacles) < self.hard_margin

    def back_out(self, pose: np.ndarray, obstacles: np.ndarray) -> bool:
        """The named recovery when boxed in: reverse along the trail (the way the base
        came) until it has room to turn in place, at most :attr:`backoff_distance`; at
        most :attr:`max_backoffs` times per path. ``False`` (the stuck stands) when there
        is no trail or the way back is not clear either."""
        if self._backoffs >= self.max_backoffs:
            return False
        way = [p for p in reversed(self.trail) if float(np.linalg.norm(p - pose[:2])) > 0.03]
        # Beyond the trail's end (or without one): straight back.
        last = way[-1] if way else pose[:2]
        way.append(last - 0.3 * np.array([math.cos(pose[2]), math.sin(pose[2])]))
        self._backing = way
        self._backed = 0.0
        if self._reverse_command(pose, obstacles) is None:
            self._backing = None
            return False
        self._backoffs += 1
        self.ctx.say(f"boxed in ({self.last_message}): backing out along the way it came, "
                     f"up to {self.backoff_distance:.2f} m")
        return True

    def _reverse_command(self, pose: np.ndarray, obstacles: np.ndarray
                         ) -> tuple[float, float] | None:
        """The reverse command towards the next trail point whose next second keeps the
        footprint clear (not closer than the hard margin, or than it is now), or None."""
        assert self._backing is not None
        while len(self._backing) > 1 and float(np.linalg.norm(self._backing[0] - pose[:2])) < 0.12:
            self._backing.pop(0)
            # The trail keeps only the way not yet backed over (what came before it).
            self.trail = list(reversed(self._backing))
        target = self._backing[0]
        d = target - pose[:2]
        # The rear points at the target: heading error of the reversed heading.
        err = math.remainder(math.atan2(d[1], d[0]) - (pose[2] + math.pi), 2 * math.pi)
        w_max = self.dwa.w_max
        now = self.dwa.turn_clearance(pose, obstacles, 0.0)
        floor = min(self.hard_margin, now) - 1e-3
        for w in (float(np.clip(1.5 * err, -w_max, w_max)), 0.0):
            v = -self.backoff_speed * max(0.2, math.cos(err)) if abs(err) < 1.2 else -0.02
            if self.dwa.arc_clearance(pose, obstacles, v, w, 1.0) >= floor:
                return v, w
        return None

    def _back_step(self, pose: np.ndarray, obstacles: np.ndarray) -> None:
        assert self._backing is not None
        if self._last_back is not None:
            self._backed += float(np.linalg.norm(pose[:2] - self._last_back))
        self._last_back = pose[:2].copy()
        cmd = None
        if (self._backed < self.backoff_distance
                and self.turn_room(pose, obstacles) < self.room_margin
                and not (len(self._backing) == 1
                         and float(np.linalg.norm(self._backing[0] - pose[:2])) < 0.03)):
            cmd = self._reverse_command(pose, obstacles)
        if cmd is None:
            # Room to turn (or as far as it goes): plan again from here (the old path began
            # where the base was boxed in), the count of back-outs kept; where no new path
            # is found, follow the old one again, stuck timer reset.
            self.ctx.say(f"backed out {self._backed:.2f} m")
            self._backing = None
            self._last_back = None
            self._command = (0.0, 0.0)
            self.dwa.reset_velocity()
            backoffs = self._backoffs
            if self._query is None or not self.plan(*self._query)[0]:
                self.dwa.set_path(self.path, self.goal_yaw)
            self._backoffs = backoffs
            return
        self._command = cmd

    def stop(self) -> None:
        self._backing = None
        self._last_back = None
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
