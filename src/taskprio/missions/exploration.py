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
    CameraCoverage,
    CameraView,
    CoverageSearch,
    DwaStatus,
    FrontierExplorer,
    Viewpoint,
    floor_targets,
)
from taskprio.navigation.footprint import Footprint

from .behaviours import MissionBehaviour
from .camera_frames import StaleFrames, blind_image
from .context import MissionContext
from .integration_state import IntegrationState, true_box
from .navigator import Navigator

__all__ = ["DetectAgain", "Explore", "WatchForObjects", "detect_objects"]


class Explore(MissionBehaviour):
    """Frontier exploration on the SLAM map, then (if wanted objects are still missing) a
    camera coverage search: next-best viewpoints (:class:`~taskprio.navigation.CoverageSearch`)
    that bring the most floor the camera has not seen yet into view, each with the turn in
    place that sweeps the camera over it, until the viewable floor is covered.

    The coverage grid is the ``watcher``'s (:attr:`WatchForObjects.coverage`: what its
    images saw); without a watcher (or a camera) there is no search.

    SUCCESS when both are done (``state.explored``); RUNNING meanwhile; FAILURE only on a
    time-out. Unreachable frontiers are blacklisted and exploration goes on; unreachable
    viewpoints are rejected and the search goes on.

    Args:
        coverage_threshold: the search ends once this fraction of the viewable floor is
            seen (or no viewpoint brings ``min_view_gain`` unseen cells into view).
    """

    moves_robot = True

    def __init__(self, name: str, ctx: MissionContext, nav: Navigator,
                 state: IntegrationState, spin_rate: float = 0.6,
                 progress_period: float = 15.0, watcher: WatchForObjects | None = None,
                 coverage_threshold: float = 0.97, min_view_gain: int = 4) -> None:
        super().__init__(name, ctx)
        self.nav, self.state, self.watcher = nav, state, watcher
        self.explorer = FrontierExplorer(min_cluster_size=6, reach=0.6)
        self.spin_rate = spin_rate
        self.progress_period = progress_period
        self.coverage_threshold, self.min_view_gain = coverage_threshold, min_view_gain
        self.goal: np.ndarray | None = None
        self.kind = "frontier"
        #: The camera coverage search once frontier exploration is complete (None before).
        self.search: CoverageSearch | None = None
        self.viewpoint: Viewpoint | None = None
        #: Viewpoints looked from, for the summary and the markers.
        self.viewpoints_visited: list[np.ndarray] = []
        self.spinning: float | None = None
        self.sweep = 2 * math.pi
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
        #: Viewpoints dropped in a row while the base stays within ``confined_radius`` m of
        #: where the first of them was dropped, before the search keeps to the normal
        #: margin's region round the robot (the way out through a narrow gap fails).
        self.max_confined_drops, self.confined_radius = 3, 0.5
        self._confined: tuple[np.ndarray, int] | None = None
        self._region_only = False
        #: Frontier goals (strike keys) the robot reached at least once.
        self.reached: set[tuple[float, float]] = set()

    def initialise(self) -> None:
        super().initialise()
        self.goal = None
        self.spinning = None
        self.viewpoint = None
        # After a fetch the map may have grown: frontiers first again, then a new search.
        self.search = None
        self._confined = None
        self._region_only = False

    def update(self) -> Status:
        ctx, nav = self.ctx, self.nav
        self._progress()
        if nav.lidar_holding():  # blind: decide nothing (an empty map has no frontiers)
            nav.stop()
            return Status.RUNNING
        if self.spinning is not None:
            return self._spin()
        if self.goal is not None:
            if nav.blocked():
                ok, _ = nav.plan(self.goal, self._goal_yaw())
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
                    self._strike(self.goal, reached=True)
                self.goal = None
                if self.viewpoint is not None:
                    self.spinning = 0.0
                    self.sweep = self.viewpoint.sweep
                    self._spin_check = -math.inf
            elif status is DwaStatus.STUCK:
                self._drop_goal(f"stuck: {nav.last_message}")
                nav.tight(True)  # the next goal with the tight tuning
            return Status.RUNNING
        # Choose the next goal: a frontier, else a viewpoint of the coverage search.
        pose = ctx.base_pose
        if self.search is None:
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
                # Frontiers the robot reached and could not uncover stay blacklisted: a
                # narrower margin does not show more from the same spot (retrying them
                # took minutes of the second pass on block layouts).
                seen = [g for g in self.explorer.blacklisted
                        if any(np.linalg.norm(g - np.array(k)) < self.explorer.blacklist_radius
                               for k in self.reached)]
                n = len(self.explorer.blacklisted) - len(seen)
                self.explorer = FrontierExplorer(min_cluster_size=6, reach=0.6)
                for g in seen:
                    self.explorer.blacklist(g)
                self.strikes = {}
                ctx.say(f"{self.name}: second pass with the narrow margin "
                        f"({nav.narrow_margin:.2f} m), retrying {n} blacklisted frontier "
                        f"goal(s) ({len(seen)} reached before stay blacklisted)")
                return Status.RUNNING
            missing = self.state.missing()
            ctx.say("frontier exploration complete"
                    + (f"; missing markers {missing}" if missing else ""))
            if not missing or self.watcher is None or self.watcher.coverage is None:
                return self._finish()
            self.search = self._new_search()
            ctx.say(f"{self.name}: camera coverage search: "
                    f"{self.search.fraction() * 100:.1f} % of the viewable floor seen, "
                    f"{int(self.search.unseen().sum())} cell(s) unseen ("
                    f"{int((self.search.unseen() & self.search.objects).sum())} of them on "
                    "mapped objects), "
                    f"{len(self.search.candidates)} candidate viewpoint(s)")
        if self.state.missing():
            vp = self.search.next_viewpoint(nav.costmap(margin=nav.narrow_margin), pose[:2])
            if vp is not None:
                self.viewpoint = vp
                yaw = None if vp.sweep >= 2 * math.pi - 1e-9 else vp.heading
                if not self._go(vp.xy, "viewpoint", yaw):
                    self.search.reject(vp)
                    self.viewpoint = None
                return Status.RUNNING
        return self._finish()

    def _finish(self) -> Status:
        self.nav.stop()
        self.state.explored = True
        if self.search is not None:
            self.ctx.say(f"{self.name}: camera coverage search done: "
                         f"{self.search.fraction() * 100:.1f} % of the viewable floor seen "
                         f"from {len(self.viewpoints_visited)} viewpoint(s), "
                         f"{int(self.search.patches().sum())} cell(s) left in unseen patches "
                         "no reachable viewpoint looks at")
        self._progress(force=True)
        return Status.SUCCESS

    def _new_search(self) -> CoverageSearch:
        assert self.watcher is not None and self.watcher.coverage is not None
        nav = self.nav
        cov = self.watcher.coverage
        # An unseen patch can hide an object once it holds the object's footprint and a
        # cell round it (nearer than that, a side of the object would have been seen).
        side = math.ceil(min(self.watcher.object_size[:2]) / cov.resolution) + 1
        search = CoverageSearch(cov, threshold=self.coverage_threshold,
                                min_gain=self.min_view_gain, min_patch=side * side,
                                turn_rate=self.spin_rate,
                                turn_radius=Footprint(self.ctx.robot.params).turn_radius,
                                target_clearance=0.5 * min(self.watcher.object_size[:2]),
                                object_size=max(self.watcher.object_size[:2]))
        # Candidates with the normal margin; where the robot stands outside its free space
        # (pressed to an obstacle after a stuck drive), the narrow one, as the planner
        # does. Where it can go is what the narrow margin connects: the normal margin's
        # region round the robot may be an island (a box in a corridor), and a search
        # from there ended with most of the floor not viewable.
        reach = nav.costmap(margin=nav.narrow_margin)
        for margin in (nav.margin, nav.narrow_margin):
            # Boxes identified already (found, placed, other ids) are not looked at again.
            search.prepare(nav.estimator.grid, nav.costmap(margin=margin),
                           self.ctx.base_pose[:2], known_objects=list(nav.objects.values()),
                           reach=reach)
            if len(search.candidates) or not search.targets.any():
                break
        if not len(search.candidates):
            self.ctx.say(f"{self.name}: no viewpoint candidate reachable from "
                         f"{np.round(self.ctx.base_pose[:2], 2).tolist()} (not in the cost "
                         "map's free space, or nothing unseen within the camera's range)")
        return search

    def _goal_yaw(self) -> float | None:
        """The heading to arrive with: a viewpoint's sweep start (none for a full turn)."""
        vp = self.viewpoint
        if self.kind != "viewpoint" or vp is None or vp.sweep >= 2 * math.pi - 1e-9:
            return None
        return vp.heading

    def _go(self, goal: np.ndarray, kind: str, goal_yaw: float | None = None) -> bool:
        self.kind = kind
        ok, why = self.nav.plan(goal, goal_yaw)
        if ok:
            self.goal = np.asarray(goal)
            self.goal_time = self.ctx.time
        else:
            if kind == "frontier":
                self.explorer.blacklist(goal)
            self.ctx.say(f"{self.name}: {kind} {np.round(goal, 2).tolist()} skipped ({why})")
        return ok

    def _drop_goal(self, why: str) -> None:
        """Give up the current goal; a frontier is blacklisted after ``max_strikes`` drops
        near the same place (a stuck DWA or a slow approach is often passing), a viewpoint
        is rejected at once."""
        self.nav.stop()
        if self.goal is not None and self.kind == "frontier":
            self._strike(self.goal)
        confined = False
        if self.kind == "viewpoint" and self.viewpoint is not None and self.search is not None:
            self.search.reject(self.viewpoint)
            self.viewpoint = None
            confined = self._count_confined()
        self.ctx.say(f"{self.name}: {self.kind} {np.round(self.goal, 2).tolist()} dropped "
                     f"({why})")
        self.goal = None
        if confined:
            self._keep_to_region()

    def _count_confined(self) -> bool:
        """Count a viewpoint dropped; whether ``max_confined_drops`` were dropped in a row
        without the base getting ``confined_radius`` away."""
        if self._region_only:
            return False
        here = self.ctx.base_pose[:2].copy()
        if (self._confined is None
                or np.linalg.norm(here - self._confined[0]) > self.confined_radius):
            self._confined = (here, 1)
        else:
            self._confined = (self._confined[0], self._confined[1] + 1)
        return self._confined[1] >= self.max_confined_drops

    def _keep_to_region(self) -> None:
        """The search keeps to the viewpoints of the normal margin's region round the
        robot: the narrow way to the others failed ``max_confined_drops`` times."""
        assert self.search is not None
        nav = self.nav
        self.ctx.say(f"{self.name}: {self.max_confined_drops} viewpoints dropped in a row "
                     f"without the base getting {self.confined_radius:.1f} m from "
                     f"{np.round(self._confined[0], 2).tolist() if self._confined else '?'}: "
                     "the camera search keeps to the free space round it")
        self.search.prepare(nav.estimator.grid, nav.costmap(margin=nav.margin),
                            self.ctx.base_pose[:2], known_objects=list(nav.objects.values()))
        self._region_only = True

    def _strike(self, goal: np.ndarray, reached: bool = False) -> None:
        key = next((k for k in self.strikes if np.linalg.norm(np.array(k) - goal)
                    < self.explorer.blacklist_radius), tuple(np.asarray(goal).tolist()))
        self.strikes[key] = self.strikes.get(key, 0) + 1
        if reached:
            self.reached.add(key)
        if self.strikes[key] >= self.max_strikes:
            self.explorer.blacklist(np.asarray(goal))
            self.ctx.say(f"{self.name}: frontier {np.round(goal, 2).tolist()} blacklisted "
                         f"after {self.strikes[key]} tries")

    def _spin(self) -> Status:
        ctx = self.ctx
        assert self.spinning is not None
        self.spinning += self.spin_rate * ctx.dt
        done = self.spinning >= self.sweep or not self.state.missing()
        if not done and ctx.time - self._spin_check >= self.nav.dwa_period - 1e-9:
            # The platform sweeps round behind the body: stop the sweep before the next
            # half second of turning would bring the footprint within the DWA's margin.
            self._spin_check = ctx.time
            ahead = self.nav.dwa.turn_clearance(ctx.base_pose,
                                                self.nav.estimator.scan_obstacles(),
                                                0.5 * self.spin_rate)
            # The tight margin (3 cm; the DWA's 5 cm cut the sweep at the first degree
            # where a viewpoint lies in a corridor).
            if ahead < self.nav.hard_margin:
                ctx.say(f"{self.name}: camera sweep cut short after "
                        f"{math.degrees(self.spinning):.0f} deg (the turn would come "
                        f"{ahead:.3f} m from an obstacle)")
                done = True
        if done:
            self.spinning = None
            if self.viewpoint is not None:
                if self.search is not None:
                    self.search.visited(self.viewpoint)
                self._confined = None
                self.viewpoints_visited.append(self.viewpoint.xy.copy())
                self.viewpoint = None
            ctx.halt()
            return Status.RUNNING
        ctx.command_whole(np.array([0.0, self.spin_rate, 0.0, 0.0, 0.0, 0.0]))
        return Status.RUNNING

    def coverage_fraction(self) -> float | None:
        """Fraction of the known floor (where an object could stand) that the camera has
        seen; ``None`` without a coverage grid."""
        if self.watcher is None or self.watcher.coverage is None:
            return None
        target = floor_targets(self.nav.estimator.grid,
                               0.5 * min(self.watcher.object_size[:2]))
        return self.watcher.coverage.fraction(target)

    def _progress(self, force: bool = False) -> None:
        ctx = self.ctx
        if not force and ctx.time - self.last_progress < self.progress_period:
            return
        self.last_progress = ctx.time
        grid = self.nav.estimator.grid
        known = float((~grid.unknown()).sum()) * grid.resolution ** 2
        st = self.state
        coverage = self.coverage_fraction()
        seen = ""
        if coverage is not None:
            seen = f", camera coverage {coverage * 100:.0f} %"
            s = ctx.extra_summary
            s["camera_coverage"] = round(coverage, 4)
            if self.search is not None:
                viewable = self.search.fraction()
                seen += f" ({viewable * 100:.0f} % of the viewable floor)"
                s["camera_coverage_viewable"] = round(viewable, 4)
                s["camera_viewpoints"] = len(self.viewpoints_visited)
        ctx.say(f"progress: map {known:.1f} m^2 known, {len(self.explorer.frontiers)} "
                f"frontier(s){seen}, objects found {len(st.found)}/{len(st.wanted)}, placed "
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
        #: The floor cells the images taken so far saw (set up with the camera).
        self.coverage: CameraCoverage | None = None
        self.last = -math.inf
        self.last_pose: np.ndarray | None = None
        #: Images that showed nothing (:func:`~taskprio.missions.camera_frames.blind_image`).
        self.blind = 0
        #: After this long (s) with nothing but such images, :attr:`camera_fault` names it.
        self.blind_fault_s = 60.0
        #: ``""``, or the mission's failure reason: the camera shows nothing for too long.
        self.camera_fault = ""
        self._blind_since: float | None = None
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
        # The marker (centred on a side face) must fit in the image, the face's width too.
        h = self.object_size[2] / 2
        view = CameraView.from_camera_info(
            camera, self.max_range, (h - self.marker_size / 2, h + self.marker_size / 2),
            target_half_width=0.5 * min(self.object_size[:2]))
        self.coverage = CameraCoverage.for_grid(view, self.nav.estimator.grid)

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
        image = self.ctx.robot.camera_image()
        now = self.ctx.time
        if blind_image(image):  # no view: neither coverage nor detections; the pose of the
            self.blind += 1     # last view stays, so the next period takes a new image here
            if self.blind == 1:
                self.ctx.say(f"{self.name}: camera image black or saturated: not a view")
            self.ctx.extra_summary["camera_blind_images"] = self.blind
            if self._blind_since is None:
                self._blind_since = now
            elif now - self._blind_since > self.blind_fault_s:
                self.camera_fault = (f"camera: every image black or saturated for "
                                     f"{now - self._blind_since:.0f} s; base stopped")
            return
        self._blind_since = None
        self.last_pose = pose.copy()
        if self.coverage is not None:
            grid = self.nav.estimator.grid
            self.coverage.observe(pose, grid.occupied() | grid.unknown())
        for marker_id, top in detect_objects(self.ctx, self.detector, self.object_size,
                                             self.max_range, image=image):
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
                   max_range: float, image: np.ndarray | None = None
                   ) -> list[tuple[int, np.ndarray]]:
    """``(marker id, object top centre in the world)`` for every marker seen in one image
    within ``max_range``; the object centre is half its depth behind the marked side face
    (ArUco_Offset). Markers not on a side face are skipped, and so is a stale image
    (:class:`~taskprio.missions.camera_frames.StaleFrames`: the previous one again although
    the base moved)."""
    from taskprio.perception import marker_in_world

    frames = getattr(ctx, "stale_frames", None)
    if frames is None:
        frames = ctx.stale_frames = StaleFrames()  # type: ignore[attr-defined]
    if image is None:
        image = ctx.robot.camera_image()
    stale = frames.stale(image, ctx.base_pose)
    detections = detector.detect(image)
    if stale and detections:
        frames.count += 1
        if frames.count == 1:
            ctx.say("camera: the image did not change although the base moved (a stale "
                    "frame); the markers in it are ignored")
        ctx.extra_summary["camera_stale_frames"] = frames.count
        return []
    out = []
    for d in detections:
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
            frames = getattr(ctx, "stale_frames", None)
            why = (f" (camera: {frames.count} stale images, the same image although the "
                   "base moved)" if frames is not None and frames.count else "")
            return self.failure(f"marker {st.current} not seen again within "
                                f"{self.timeout:.0f} s{why}")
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
        if self.nav.lidar_holding():  # no usable scan: the base holds
            rate = 0.0
        self.turned += abs(rate) * ctx.dt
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
