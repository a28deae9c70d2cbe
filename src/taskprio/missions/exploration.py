"""Mission I's exploration and detection behaviours: frontier exploration with a camera
sweep (:class:`Explore`), watching for wanted markers while driving
(:class:`WatchForObjects`) and detecting again from close (:class:`DetectAgain`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from py_trees.common import Status

from taskprio.interface import NotAvailableError
from taskprio.navigation import (
    CostMap,
    DwaStatus,
    FrontierExplorer,
)

from .behaviours import MissionBehaviour
from .context import MissionContext
from .integration_state import IntegrationState, true_box
from .navigator import Navigator

__all__ = ["DetectAgain", "Explore", "WatchForObjects", "detect_objects"]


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


def _record_detection_error(ctx: MissionContext, marker_id: int, top: np.ndarray) -> None:
    box = true_box(ctx, marker_id)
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
