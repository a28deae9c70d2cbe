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
    |    |    |- Explore (frontiers, then camera coverage from next-best viewpoints)
    |    |    '- Watch for wanted markers
    |    '- Fetch if an object is waiting
    |         |- Go to pick vicinity (plan + DWA) -> Detect again -> ArUco offset
    |         |- obstacle on -> offset -> down -> pick -> up -> obstacle off
    |         |- onto the platform -> arm home -> Go to place vicinity (plan + DWA)
    |         '- from the platform -> obstacle on -> place -> up -> arm home -> back away
    |            -> obstacle off
    '- Every wanted object placed?
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import py_trees
from py_trees.common import Status

from taskprio.robots.params import TURTLEBOT

from .behaviours import AdjustEE, MissionBehaviour
from .context import MissionContext
from .exploration import DetectAgain, Explore, WatchForObjects
from .integration_progress import ProgressWatch
from .integration_state import IntegrationState, true_box
from .integration_timing import PhaseClock
from .nav_topics import NavTopics
from .navigate_to import NavigateTo
from .navigator import Navigator
from .recovery import BackAway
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
#: The DWA's speed limits in mission I where the scenario sets no ``drive_velocity`` (m/s,
#: rad/s), as the shipped scenarios: below the Kobuki's 0.5 m/s and 1.5 rad/s, where the
#: SLAM map drifts more (docs/navigation.md, "Mission I: time, time-outs and stalls").
DEFAULT_DRIVE_VELOCITY = (0.3, 1.0)


def parse_targets(parser: Any, t: dict, world: Any) -> IntegrationTargets:
    """``[targets]`` of mission I (its registry record's parser; the scenario parser names
    file and key in every error)."""
    s = "targets"
    known = {"marker_ids", "places", "object_size", "marker_size", "clearance",
             "place_clearance", "vicinity_distance", "place_distance", "detection_range",
             "map_size", "require_all", "detection_period", "wall_timeout_s",
             "place_tolerance", "drive_velocity", "stall_timeout_s"}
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
        "stall_timeout_s": parser.number(t, s, "stall_timeout_s", 240.0, positive=True),
    }
    out["drive_velocity"] = DEFAULT_DRIVE_VELOCITY
    if "drive_velocity" in t:
        drive = parser.vector(t, s, "drive_velocity", 2, DEFAULT_DRIVE_VELOCITY, positive=True)
        p = TURTLEBOT
        if drive[0] > p.max_linear_velocity + 1e-9 or drive[1] > p.max_angular_velocity + 1e-9:
            raise parser.fail("targets.drive_velocity", list(drive),
                              f"must be within the Kobuki's limits ({p.max_linear_velocity} "
                              f"m/s, {p.max_angular_velocity} rad/s)")
        out["drive_velocity"] = (float(drive[0]), float(drive[1]))
    require_all = t.get("require_all", True)
    if not isinstance(require_all, bool):
        raise parser.fail("targets.require_all", require_all, "must be true or false")
    out["require_all"] = require_all
    return IntegrationTargets(**out)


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
    and, per object, written to ``summary_key`` (m) in the summary.

    The mission re-localises twice per place: once at the place vicinity (before the arm
    takes the object from the platform) and once more with the cup above the place, right
    before it moves down (``relocalised_before_down_m``): the whole-robot move to the place
    offset drives and turns the base again, and that last pose is the one the object is
    put down from."""

    def __init__(self, name: str, ctx: MissionContext, nav: Navigator,
                 state: IntegrationState, summary_key: str = "relocalised_m") -> None:
        super().__init__(name, ctx, nav, state)
        self.summary_key = summary_key

    def update(self) -> Status:
        self.nav.stop()
        accepted, moved = self.nav.estimator.relocalise()
        key = str(self.state.current)
        self.ctx.extra_summary.setdefault(self.summary_key, {})[key] = round(moved, 4)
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
        box = true_box(ctx, k)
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
                box = true_box(self.ctx, k)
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
    nav = Navigator(ctx, estimator, object_radius=0.5 * math.hypot(size[0], size[1]) + 0.02,
                    drive_velocity=t["drive_velocity"])
    watcher = WatchForObjects("Watch for wanted markers", ctx, nav, state, t["marker_size"],
                              size, t["detection_range"], t["detection_period"])
    clearance = t["clearance"]

    def current_top() -> np.ndarray:
        assert state.current is not None
        return state.found[state.current]

    def standoff(target: Callable[[], np.ndarray], distance: float) -> Callable[[], tuple]:
        """The base pose to drive to before working on ``target()``: see
        :meth:`Navigator.standoff`."""
        return lambda: nav.standoff(target(), distance)

    def place_xy() -> np.ndarray:
        assert state.current is not None
        return state.places[state.current]

    platform = PlatformHeights(ctx, size[2], clearance, t["place_clearance"])
    floor = floor_heights(size[2], clearance, t["place_clearance"])
    go_to_pick = NavigateTo("Go to pick vicinity", ctx, nav,
                            standoff(current_top, t["vicinity_distance"]),
                            what=lambda: f"pick vicinity of marker {state.current}",
                            watcher=watcher)
    detect = DetectAgain("Detect_ArUco (close)", ctx, nav, state, watcher)
    go_to_place = NavigateTo("Go to place vicinity", ctx, nav,
                             standoff(place_xy, t["place_distance"]),
                             what=lambda: f"place location of marker {state.current}")
    relocalise = [Relocalise("Re-localise against the map", ctx, nav, state),
                  Relocalise("Re-localise before moving down", ctx, nav, state,
                             summary_key="relocalised_before_down_m")]
    picking = [
        AdjustEE("Arm out of camera view", ctx),
        detect,
        *pick(ctx, current_top, "whole", clearance, obstacle=lambda: current_top()[:2]),
        _Forget("Forget picked object", ctx, nav, state),
    ]
    carrying = carry_and_place(ctx, platform, place_xy, floor,
                               go_to_place=[go_to_place, relocalise[0]],
                               after_placing=[AdjustEE("Arm home after placing", ctx),
                                              BackAway("Back away from the place", ctx,
                                                       place_xy, nav, t["place_distance"])],
                               before_down=[relocalise[1]])
    loading = carrying[:carrying.index(go_to_place)]  # onto the platform, arm home
    placing = carrying[carrying.index(go_to_place) + 1:]
    fetch = [go_to_pick, *picking, *carrying, MarkPlaced("Mark placed", ctx, nav, state)]
    explore = Explore("Explore", ctx, nav, state, watcher=watcher)
    adjust = AdjustEE("Adjust_EE", ctx)
    clock = PhaseClock(explore, nav, [
        (go_to_pick, "navigate_to_pick"), (go_to_place, "navigate_to_place"),
        (detect, "detect_again"), *((r, "relocalise") for r in relocalise),
        (adjust, "arm_start"), *((b, "pick") for b in picking + loading),
        *((b, "place") for b in placing)])
    cycle = explore_then_fetch(explore, watcher,
                               IfCurrent("No object waiting", ctx, state), fetch)
    children = [
        adjust,
        RepeatUntil("Repeat until explored", cycle,
                    lambda: state.explored and state.current is None and not state.waiting()),
        AllPlaced("Every wanted object placed", ctx, state, t["require_all"],
                  t["place_tolerance"]),
    ]
    progress = ProgressWatch(ctx, estimator.grid, state, watcher, t["stall_timeout_s"])
    root = _MissionRoot("Task I", ctx, nav, estimator, state, t["wall_timeout_s"], clock,
                        progress, children=children)
    root.watcher = watcher
    from .nav_markers import attach

    attach(root, ctx, nav, state)  # frontier and detection markers in the MCAP log
    ctx.integration = (nav, estimator, state)  # type: ignore[attr-defined]
    ctx.base_guard = nav.guard  # whole-robot motions stop the base short of walls

    def clearance_points() -> np.ndarray:
        """What whole-robot motions keep the base's footprint off (the base-clearance task):
        the scan and the known boxes, placed ones included, but the one being fetched."""
        return nav.obstacles(exclude=None if state.current is None
                             else f"object {state.current}")

    ctx.controllers.clearance_points = clearance_points
    ctx.controllers.clearance_distance = nav.clearance_distance

    def write_map(run_dir: Any) -> None:
        from .integration_metrics import draw_map

        draw_map(run_dir / "map.png", ctx, estimator, state)

    ctx.run_dir_hooks = [write_map]  # type: ignore[attr-defined]  # called by the runner
    return root


class _Forget(_Bookkeeping):
    """The picked object is no longer an obstacle on the floor (nor in the map)."""

    def update(self) -> Status:
        self.nav.picked(f"object {self.state.current}")
        return Status.SUCCESS


class _MissionRoot(Seq):
    """The root sequence of mission I: it fails the mission with a named reason once
    ``wall_timeout_s`` seconds of wall-clock time have gone by (the runner's ``timeout_s``
    bounds simulated time; this bounds a run that is slower than expected), and writes the
    mission's figures into the summary whenever it ends (success, failure, time-out or
    interruption). It fails the mission too, with the base stopped, once the lidar gave no
    usable scan for the estimator's ``fault_s`` (:attr:`SlamEstimator.lidar_fault`), SLAM
    is lost (:attr:`SlamEstimator.slam_fault`) or the camera gave nothing but black or
    saturated images for a minute (:attr:`WatchForObjects.camera_fault`)."""

    def __init__(self, name: str, ctx: MissionContext, nav: Navigator,
                 estimator: SlamEstimator, state: IntegrationState, wall_timeout: float,
                 clock: PhaseClock, progress: ProgressWatch,
                 children: list[py_trees.behaviour.Behaviour]) -> None:
        super().__init__(name, memory=True, children=children)
        self.ctx, self.nav, self.estimator, self.state = ctx, nav, estimator, state
        self.clock, self.progress = clock, progress
        self.wall_timeout = float(wall_timeout)
        self.wall_start: float | None = None
        #: Its camera faults fail the mission too (set by :func:`task_i`).
        self.watcher: WatchForObjects | None = None
        self.topics = NavTopics(ctx, nav, estimator)

    def tick(self):  # type: ignore[no-untyped-def]
        import time

        now = time.monotonic()
        if self.wall_start is None:
            self.wall_start = now
        reason = ""
        if now - self.wall_start > self.wall_timeout:
            reason = (f"mission timed out after {self.wall_timeout:.0f} s of wall-clock time "
                      f"(at {self.ctx.time:.0f} s simulated)")
        elif self.estimator.lidar_fault:
            reason = self.estimator.lidar_fault
        elif self.estimator.slam_fault:
            reason = self.estimator.slam_fault
        elif self.watcher is not None and self.watcher.camera_fault:
            reason = self.watcher.camera_fault
        if reason:
            self.nav.stop()
            self.ctx.fail(reason)
            self.stop(Status.FAILURE)
            yield self
            return
        stalled = self.progress.stalled()
        if stalled is not None:
            self.nav.stop()
            self.ctx.fail(f"mission stalled while in {self.clock.current}: {stalled}")
            self.stop(Status.FAILURE)
            yield self
            return
        self.topics.log()
        yield from super().tick()
        self.clock.book(self.ctx.time)

    def terminate(self, new_status: Status) -> None:
        super().terminate(new_status)
        self.clock.flush(self.ctx.time)
        self.ctx.extra_summary.update(self.clock.summary())
        with contextlib.suppress(Exception):  # the log may be closed already
            self.topics.log(force=True)
        from .integration_metrics import report

        try:
            report(self.ctx, self.nav, self.estimator, self.state)
        except Exception as exc:  # never hide the mission's own outcome
            self.ctx.say(f"mission I figures not computed: {type(exc).__name__}: {exc}")
