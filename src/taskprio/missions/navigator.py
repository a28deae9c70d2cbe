"""Mission I's navigation: global planning (OMPL) over the SLAM cost map and DWA driving
(:class:`Navigator`). The go-to behaviour built on it is :class:`.navigate_to.NavigateTo`;
the recoveries below it (backing out when boxed in, the whole-robot motions' last-resort
stop) are in :mod:`.recovery`."""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np

from taskprio.interface import NotAvailableError, RobotFaultError
from taskprio.navigation import (
    CostMap,
    DwaConfig,
    DwaStatus,
    DynamicWindow,
    PathPlanner,
    path_blocked,
)
from taskprio.navigation.depth_memory import DepthMemory
from taskprio.navigation.depth_obstacles import DepthObstacleConfig, KeepOut, depth_points
from taskprio.navigation.footprint import Footprint

from .context import MissionContext
from .recovery import BackOut, BaseGuard
from .slam_estimator import SlamEstimator

__all__ = ["Navigator"]


class Navigator:
    """Global planning over the SLAM map and DWA driving, for the mission's behaviours.

    Known objects (seen and not picked, or placed) are added to the map as round obstacles,
    since a low box may be under the lidar's plane. Boxes not identified yet come from the
    camera's depth image where the robot has one (:meth:`observe_depth`, while driving):
    remembered in :attr:`depth`, they are obstacles to the DWA and in the cost map too.
    """

    def __init__(self, ctx: MissionContext, estimator: SlamEstimator,
                 object_radius: float,
                 drive_velocity: tuple[float, float] | None = None) -> None:
        self.ctx = ctx
        self.estimator = estimator
        p = ctx.robot.params
        self.planner = PathPlanner()
        # The DWA drives within the Kobuki's own limits (or tighter ``drive_velocity``,
        # m/s and rad/s); the controller's max_velocity is for whole-robot motions.
        max_v, max_w = drive_velocity or (p.max_linear_velocity, p.max_angular_velocity)
        self.dwa = DynamicWindow(p, max_linear_velocity=max_v, max_angular_velocity=max_w)
        self.dwa_period = self.dwa.config.dt
        self.normal_config = self.dwa.config
        #: Clearances of planned paths from the map's walls beyond the body, m, the
        #: comfortable one first: a planner query keeps the first that leaves a path and
        #: relaxes step by step to the last (a gap between furniture and a wall or a post
        #: that the base fits through). 10 cm left the body 2-4 cm from a block's corner
        #: with 8 cm, 12 cm made the robot drive 60 % farther.
        self.margins: tuple[float, ...] = (0.10, 0.075, 0.05)
        #: The boxed-in recovery (:class:`~.recovery.BackOut`: the trail of the way the
        #: base came, reverse commands along it).
        self.backout = BackOut(self.dwa, ctx.say, 0.03)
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
        #: :meth:`map_key` of the map the current path was planned or last checked on.
        self.path_map_version: tuple[int, int, int] | None = None
        #: Distance driven under DWA, m.
        self.distance = 0.0
        self._last_pose: np.ndarray | None = None
        self.last_message = ""
        self.goal_yaw: float | None = None
        #: :meth:`guard`, the last resort of whole-robot motions
        #: (:class:`~.recovery.BaseGuard`; its ``margin``, ``horizon`` and ``stops``).
        self.stop_guard = BaseGuard(self.dwa, lambda: ctx.base_pose, self.scan_points,
                                    ctx.say)
        #: The least clearance of the footprint from the scan and the known boxes that the
        #: base-clearance task keeps in whole-robot motions (m): the DWA's hard margin; the
        #: guard's margin (1.5 cm) below it is the last resort.
        self.clearance_distance = self.hard_margin
        self._lidar_held = False
        self._query: tuple[np.ndarray, float | None, float] | None = None
        #: Base spots :meth:`standoff` does not choose (where the base could not turn to
        #: face the target); the go-to behaviour fills and clears it.
        self.avoid: list[np.ndarray] = []
        self._dwa_margin(self.margin)
        #: Low obstacles seen in depth images (cells of 5 cm), not yet identified boxes.
        self.depth = DepthMemory(0.05)
        #: Seconds between depth images while the base drives (each costs a render).
        self.depth_period = 0.5
        #: ... and once the base moved this far (m) or turned this much (rad) since the
        #: last: 2 m of range see a box many frames ahead, the 54 deg field overlaps.
        self.depth_travel = (0.2, 0.3)
        self.depth_config = DepthObstacleConfig(max_height=p.lidar_height)
        #: ``None`` until the first try; ``False`` where the robot has no depth image.
        self.depth_available: bool | None = None
        #: With a depth image the DWA turns to the path first while the heading error to
        #: its carrot is above this (rad; within the camera's 27 deg half field of view).
        self.depth_rotate_heading = 0.35
        #: Depth images that could not be used (wrong size, not numbers): skipped.
        self.depth_bad_frames = 0
        self._last_depth = -math.inf
        self._depth_pose: np.ndarray | None = None
        self._camera = None

    @property
    def hard_margin(self) -> float:
        """The DWA's hard margin from the scan on a path of the last (narrowest) margin
        and after it got stuck, m; on comfortable paths it keeps
        ``normal_config.safety_margin`` (5 cm). Nothing ever comes closer. (The boxed-in
        test of :attr:`backout` uses it too.)"""
        return self.backout.hard_margin

    @hard_margin.setter
    def hard_margin(self, value: float) -> None:
        self.backout.hard_margin = float(value)

    @property
    def trail(self) -> list[np.ndarray]:
        """The way the base came (SLAM positions every 5 cm, newest last): the named
        recovery :meth:`back_out` reverses along it when the base is boxed in."""
        return self.backout.trail

    @trail.setter
    def trail(self, value: list[np.ndarray]) -> None:
        self.backout.trail = list(value)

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
            # Identified: its depth cells are this object from now on (and must not stay
            # behind once it is picked).
            self.depth.forget(self.objects[key], self.object_radius + 0.05)
        self._objects_version += 1

    def picked(self, key: str) -> None:
        """The known object ``key`` was picked up: it is no obstacle any more, and the
        map forgets the lidar's returns of it there (the scans before the pick saw it, and
        a rebuild after a loop closure would put it back, closing a passage it stood in).
        """
        xy = self.objects.get(key)
        self.set_object(key, None)
        if xy is not None:
            self.estimator.clear_area(xy, self.object_radius + 0.5 * self.estimator.grid.resolution)

    # ------------------------------------------------------------------ depth
    def observe_depth(self, force: bool = False) -> bool:
        """Take a depth image (every :attr:`depth_period` s, once the base moved or turned
        :attr:`depth_travel` since the last) and remember the low obstacles in it that are not
        known objects, forget those where it sees the floor. Left out: the footprint, the
        cup (and the box it holds) and the known objects' discs. ``False`` where the robot
        has no depth image (then never asked again: the mission works without it)."""
        if self.depth_available is False:
            return False
        ctx = self.ctx
        if not force and ctx.time - self._last_depth < self.depth_period - 1e-9:
            return True
        pose = ctx.base_pose
        if not force and self._depth_pose is not None:
            moved = pose - self._depth_pose
            if (math.hypot(moved[0], moved[1]) < self.depth_travel[0]
                    and abs(math.remainder(moved[2], 2 * math.pi)) < self.depth_travel[1]):
                return True
        self._last_depth = ctx.time
        try:
            if self._camera is None:
                self._camera = ctx.robot.camera_info()
            depth = ctx.robot.depth_image()
        except RobotFaultError:
            raise  # the mission's named fault, not a missing sensor
        except (NotAvailableError, RuntimeError) as exc:
            self.depth_available = False
            ctx.say(f"no depth image ({exc}): low obstacles only from identified markers")
            return False
        if not self.depth_available:
            # The camera is the only sensor of low obstacles: turn to the path before
            # driving it, so that the camera has seen the way (DwaConfig.rotate_heading).
            self.normal_config = dataclasses.replace(
                self.normal_config, rotate_heading=self.depth_rotate_heading)
            self._dwa_margin(self.path_margin)
        self.depth_available = True
        cup = ctx.ee_position()[:2]
        held = ctx.robot.object_held
        keep_out = [KeepOut(cup, cup, self.object_radius + 0.03 if held else 0.06)]
        reach = self.depth_config.max_range + 0.5  # objects farther off are not in view
        keep_out += [KeepOut(xy, xy, self.object_radius + 0.05) for xy in self.objects.values()
                     if math.hypot(*(xy - pose[:2])) < reach]
        try:
            seen = depth_points(depth, self._camera, pose, ctx.robot.params.body_radius,
                                self.depth_config, keep_out)
        except (ValueError, TypeError) as exc:  # a bad frame: skipped, named once
            self.depth_bad_frames += 1
            if self.depth_bad_frames == 1:
                ctx.say(f"depth image skipped: {exc}")
            ctx.extra_summary["depth_bad_frames"] = self.depth_bad_frames
            return True
        self._depth_pose = pose.copy()
        if len(seen.obstacles):
            # What the lidar maps already (walls, furniture legs) is not remembered twice.
            seen = dataclasses.replace(seen, obstacles=seen.obstacles[
                ~self._near_mapped(seen.obstacles)])
        before = self.depth.version
        self.depth.update(seen)
        if self.depth.version != before and len(self.depth):
            ctx.extra_summary["depth_obstacle_cells"] = len(self.depth)
        return True

    def _near_mapped(self, points: np.ndarray) -> np.ndarray:
        """Mask of the ``points`` within one cell of a cell the SLAM map holds occupied."""
        grid = self.estimator.grid
        occupied = grid.occupied()
        cells = grid.world_to_cell(points)
        out = np.zeros(len(points), dtype=bool)
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                c = cells + (di, dj)
                ok = ((c >= 0) & (c < np.asarray(occupied.shape))).all(axis=1)
                out[ok] |= occupied[c[ok, 0], c[ok, 1]]
        return out

    def depth_obstacles(self) -> np.ndarray:
        """The remembered depth obstacle points within 3 m of the base (map frame, n x 2)."""
        return self.depth.points(self.ctx.base_pose[:2], 3.0)

    def map_key(self) -> tuple[int, int, int]:
        """What the cost maps are built from, as versions: the SLAM grid, the known
        objects and the depth memory (any change means a new cost map)."""
        return (self.estimator.map_version, self._objects_version, self.depth.version)

    def costmap(self, unknown_is_free: bool = False, margin: float | None = None,
                without: np.ndarray | None = None) -> CostMap:
        """The inflated cost map of the current SLAM map with ``margin`` (default
        :attr:`margin`; cached per map version). ``without``: a map point whose object is
        left out (the known object there and the lidar's returns of it; not cached), for
        the room the base has once that object is picked or the base backed off it."""
        margin = self.margin if margin is None else float(margin)
        key = self.map_key()
        cached = self._cache.get(margin)
        plain = not unknown_is_free and without is None
        if cached is not None and cached[0] == key and plain:
            return cached[1]
        grid = self.estimator.grid
        objects = list(self.objects.values())
        if without is not None:
            skip = np.asarray(without, dtype=float)[:2]
            objects = [xy for xy in objects if np.hypot(*(xy - skip)) > self.object_radius]
        if objects or len(self.depth) or without is not None:
            grid = copy.copy(grid)
            grid.log_odds = self.estimator.grid.log_odds.copy()
            res, r = grid.resolution, self.object_radius
            if without is not None:
                grid.hits, grid.passes = grid.hits.copy(), grid.passes.copy()
                grid.clear_disc(skip, r + 0.5 * res)
            cells = grid.world_to_cell(self.depth.points())
            cells = cells[grid.in_bounds(cells)]
            grid.log_odds[cells[:, 0], cells[:, 1]] = grid.clamp
            for xy in objects:
                grid.log_odds[grid.disc_cells(xy, r)] = grid.clamp
        cm = CostMap(grid, self.ctx.robot.params.body_radius, safety_margin=margin,
                     unknown_is_free=unknown_is_free)
        if plain:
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
        not know yet (get as close as the map allows, the lidar fills it in, ask again),
        and for a spot farther than ``distance + 0.25`` m while the base is not there yet
        (nearer sides may be known from there).

        Raises:
            ValueError: no reachable free space towards the target.
        """
        from .navigate import home_ee_offset

        ctx, p = self.ctx, self.ctx.robot.params
        xy = np.asarray(target_xy, dtype=float)[:2]
        reach = float(np.hypot(*home_ee_offset(ctx)))
        turn = Footprint(p).turn_radius + self.hard_margin + 0.5 * self.estimator.grid.resolution
        optimistic = self.costmap(unknown_is_free=True)
        # Where the whole-robot motion leaves the base the target itself is gone (picked)
        # or behind it (the base backs off a place): its room leaves the target out.
        left = self.costmap(without=xy)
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
                        if any(np.hypot(*(cand - a)) < 0.2 for a in self.avoid):
                            continue
                        # Room counts unknown cells as walls (a block's face the lidar
                        # has not seen yet left a spot 26 cm from it, where the base
                        # could not turn to face the target).
                        if need_room and not (
                                cm.guarded_clearance(cand)[0] >= turn
                                and left.guarded_clearance(
                                    xy + min(reach, dist) * u)[0] >= turn):
                            continue
                        # Clear line to within 0.35 m of the target.
                        n = max(int((dist - 0.35) / 0.05), 1)
                        line = cand + (xy - cand) * (np.arange(n + 1)[:, None] / n) * (
                            (dist - 0.35) / dist)
                        # Unknown cells around the object (its lidar shadow) do not count.
                        if (optimistic.clearance(line) >= p.body_radius + 0.04).all():
                            # Far off (the nearer sides unknown yet, or blocked): a step
                            # there first, for the lidar to fill in the target's
                            # surroundings; asked again from there, the spot is final.
                            final = bool(dist <= distance + 0.25 or np.linalg.norm(
                                cand - ctx.base_pose[:2]) < 0.3)
                            return cand, math.atan2(-u[1], -u[0]), final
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
        step to the hard minimum) or, as the last resort, the DWA's own
        :attr:`hard_margin` (a gap between a box and a wall that the 5 cm cells close at
        5 cm: the base keeps the hard margin from the scan there as everywhere); the
        DWA's margins follow the path's."""
        self.backout.record(self.ctx.base_pose)
        self._query = (np.asarray(goal_xy, dtype=float)[:2].copy(), goal_yaw, search_radius)
        first = ""
        ladder = self.margins
        if self.hard_margin < self.narrow_margin - 1e-9:
            ladder = (*ladder, self.hard_margin)
        for margin in ladder:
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
        self.backout.count = 0
        self.backout.cancel()
        self._dwa_margin(margin)
        self.path_map_version = self.map_key()
        self.dwa.set_path(path, goal_yaw)
        self.dwa.reset_velocity(*self.estimator.velocity)
        self._last_dwa = -math.inf
        return True, ""

    def blocked(self) -> bool:
        """Whether the map changed under the rest of the path so that it is now blocked
        (never while backing out: that plans again from where it gets out)."""
        version = self.map_key()
        if version == self.path_map_version or len(self.path) == 0 or self.backout.active:
            return False
        self.path_map_version = version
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
        if not self.backout.active:
            self.backout.record(pose)
        self.observe_depth()
        status = DwaStatus.MOVING
        if self.lidar_holding():  # driving blind: hold still until scans come back
            self._command = (0.0, 0.0)
            self.dwa.reset_velocity()
        elif ctx.time - self._last_dwa >= self.dwa_period - 1e-9:
            self._last_dwa = ctx.time
            obstacles = self.obstacles()
            if self.backout.active:
                self._back_step(pose, obstacles)
            else:
                cmd = self.dwa.step(pose, obstacles)
                self._command = (cmd.v, cmd.w)
                status = cmd.status
                self.last_message = cmd.message
                # Unable to turn to the goal heading at the goal: backing out and coming
                # back to the same spot does not help; the caller chooses another.
                if (status is DwaStatus.STUCK and not self.dwa.cannot_turn_at_goal
                        and self.boxed_in(pose, obstacles)
                        and self.back_out(pose, obstacles)):
                    status = DwaStatus.MOVING
        ctx.command_whole(np.array([self._command[0], self._command[1], 0.0, 0.0, 0.0, 0.0]))
        return status

    def guard(self, zeta: np.ndarray) -> np.ndarray:
        """``zeta`` of a whole-robot motion with the base stopped short of what the lidar
        sees (:class:`~.recovery.BaseGuard`): the ``ctx.base_guard`` of mission I. With no
        usable lidar scan (:meth:`lidar_holding`) the base holds, the arm goes on."""
        if self.lidar_holding() and (zeta[0] != 0.0 or zeta[1] != 0.0):
            out = np.array(zeta, dtype=float)
            out[:2] = 0.0
            return out
        return self.stop_guard(zeta)

    def lidar_holding(self) -> bool:
        """Whether the estimator has had no usable lidar scan for a while
        (:attr:`SlamEstimator.lidar_holding`): the base must not move (said once)."""
        holding = bool(getattr(self.estimator, "lidar_holding", False))
        if holding and not self._lidar_held:
            self.ctx.say(f"base held: no usable lidar scan "
                         f"({self.estimator.scan_problem or 'none came'})")
        self._lidar_held = holding
        return holding

    def scan_points(self) -> np.ndarray:
        """The latest scan's points (map frame, n x 2) without the box in the cup: a held
        box crosses the lidar's plane in front of the body (in MuJoCo, on the real robot)
        and is no obstacle to the base; points within the box's radius (+3 cm) of the cup
        are left out while the cup holds one."""
        points = self.estimator.scan_obstacles()
        if len(points) and self.ctx.robot.object_held:
            cup = self.ctx.ee_position()[:2]
            points = points[np.hypot(*(points - cup).T) > self.object_radius + 0.03]
        return points

    def obstacles(self, exclude: str | None = None) -> np.ndarray:
        """What the DWA keeps clear of: the latest scan, the depth obstacles
        (:meth:`depth_obstacles`) and the known objects' rims (map frame, n x 2), without
        the object called ``exclude`` (the one being picked: the base must come close to
        it): neither its rim nor the scan's or depth's points inside it (a lidar whose plane
        crosses the box sees it)."""
        obstacles = self.scan_points()
        low = self.depth_obstacles()
        if len(low):
            obstacles = np.vstack([obstacles, low])
        skip = self.objects.get(exclude) if exclude is not None else None
        if skip is not None and len(obstacles):
            far = np.hypot(*(obstacles - skip).T) > self.object_radius + 0.02
            obstacles = obstacles[far]
        extra = [xy + self.object_radius * np.array([math.cos(a), math.sin(a)])
                 for key, xy in self.objects.items() if key != exclude
                 for a in np.linspace(0, 2 * np.pi, 12)]
        if extra:
            obstacles = np.vstack([obstacles, np.array(extra)])
        return obstacles

    # ------------------------------------------------------------------ boxed in
    def turn_room(self, pose: np.ndarray, obstacles: np.ndarray) -> float:
        """Smallest clearance of the footprint from ``obstacles`` over a full turn in
        place at ``pose``, m."""
        return self.backout.turn_room(pose, obstacles)

    def boxed_in(self, pose: np.ndarray, obstacles: np.ndarray) -> bool:
        """Whether the base cannot turn in place by a full turn without coming closer than
        the hard margin (:meth:`~.recovery.BackOut.boxed_in`)."""
        return self.backout.boxed_in(pose, obstacles)

    def back_out(self, pose: np.ndarray, obstacles: np.ndarray) -> bool:
        """The named recovery when boxed in (:meth:`~.recovery.BackOut.start`): reverse
        along the trail until there is room to turn; ``False`` when it cannot."""
        return self.backout.start(pose, obstacles, self.last_message)

    def _back_step(self, pose: np.ndarray, obstacles: np.ndarray) -> None:
        cmd = self.backout.step(pose, obstacles)
        if cmd is None:
            # Room to turn (or as far as it goes): plan again from here (the old path began
            # where the base was boxed in), the count of back-outs kept; where no new path
            # is found, follow the old one again, stuck timer reset.
            self._command = (0.0, 0.0)
            self.dwa.reset_velocity()
            backoffs = self.backout.count
            if self._query is None or not self.plan(*self._query)[0]:
                self.dwa.set_path(self.path, self.goal_yaw)
            self.backout.count = backoffs
            return
        self._command = cmd

    def stop(self) -> None:
        self.backout.cancel()
        self._command = (0.0, 0.0)
        self.dwa.reset_velocity()
        self.ctx.halt()
