"""Behaviours of task H: find the object by its ArUco marker (report 4.9).

* :class:`DetectArUco` grabs a camera image, detects the scenario's marker ids and writes the
  marker's world pose (camera -> mount -> dead-reckoned base -> world) and a detection flag
  to the blackboard.
* :class:`ArUcoOffset` turns the marker pose (the centre of a side face) into the top centre
  of the object, where the suction cup goes.
* :class:`SearchTurn` turns the base in place while the marker is not visible, and gives up
  with a clear reason after a while.
"""

from __future__ import annotations

import math

import numpy as np
from py_trees.common import Access, Status

from taskprio.interface import NotAvailableError
from taskprio.perception import MarkerDetector, marker_in_world

from .behaviours import MissionBehaviour
from .context import Goal, MissionContext

__all__ = ["ArUcoOffset", "DetectArUco", "SearchTurn"]


class DetectArUco(MissionBehaviour):
    """Detect the target marker in one camera image.

    SUCCESS (and ``marker_pose``, ``marker_detected`` on the blackboard) when a marker with
    one of ``marker_ids`` is seen within ``max_range``; FAILURE otherwise. Markers with other
    ids are ignored and reported in the log. Images are taken at most every
    ``period`` simulated seconds (FAILURE in between: nothing new seen).
    """

    records_subtask = False

    def __init__(self, name: str, ctx: MissionContext, marker_ids: list[int],
                 marker_size: float, max_range: float = 2.0, period: float = 0.2) -> None:
        super().__init__(name, ctx)
        self.marker_ids = list(marker_ids)
        self.marker_size = marker_size
        self.max_range = max_range
        self.period = period
        self.last_image = -math.inf
        self.detector: MarkerDetector | None = None
        self.blackboard.register_key("marker_pose", access=Access.WRITE)
        self.blackboard.register_key("marker_detected", access=Access.WRITE)
        self.ignored: set[int] = set()

    def setup(self, **kwargs: object) -> None:
        self.blackboard.marker_detected = False
        try:
            camera = self.ctx.robot.camera_info()
        except NotAvailableError:
            return  # reported as the failure reason when the behaviour runs
        self.detector = MarkerDetector(camera, self.marker_size, allowed_ids=self.marker_ids)

    def update(self) -> Status:
        ctx = self.ctx
        if self.detector is None:
            return self.failure(f"cannot look for markers: {type(ctx.robot).__name__} has no "
                                "camera (run task H in the MuJoCo simulator)")
        assert self.detector is not None
        if ctx.time - self.last_image < self.period - 1e-9:
            return Status.FAILURE
        self.last_image = ctx.time
        image = ctx.robot.camera_image()
        detections = self.detector.detect(image)
        for marker_id in self.detector.last_ignored_ids:
            if marker_id not in self.ignored:
                self.ignored.add(marker_id)
                ctx.say(f"{self.name}: ignoring marker id {marker_id} (not a target)")
                ignored = ctx.extra_summary.setdefault("ignored_marker_ids", [])
                if marker_id not in ignored:
                    ignored.append(marker_id)
        if ctx.detection_sink is not None:
            for d in detections:
                ctx.detection_sink(ctx.time, d.marker_id,
                                   marker_in_world(d, self.detector.camera, ctx.base_pose),
                                   d.distance)
        visible = [d for d in detections if d.distance <= self.max_range]
        if not visible:
            return Status.FAILURE
        best = min(visible, key=lambda d: d.distance)
        pose = marker_in_world(best, self.detector.camera, ctx.base_pose)
        self.blackboard.marker_pose = pose
        self.blackboard.marker_detected = True
        ctx.say(f"{self.name}: marker {best.marker_id} at {np.round(pose[:3, 3], 3).tolist()} "
                f"({best.distance:.2f} m away)")
        return Status.SUCCESS


class ArUcoOffset(MissionBehaviour):
    """From the detected marker (centre of a side face) to the top centre of the object.

    The object centre lies half the object's depth behind the face, along the face's
    horizontal normal (the marker's z axis points out of the face); the top is half the
    height above. Writes ``object_top`` (world NED) and ``goal`` (a point ``clearance``
    above it, whole-robot controller).
    """

    records_subtask = False

    def __init__(self, name: str, ctx: MissionContext, size: tuple[float, float, float],
                 clearance: float) -> None:
        super().__init__(name, ctx)
        self.size = size
        self.clearance = clearance
        self.blackboard.register_key("marker_pose", access=Access.READ)
        self.blackboard.register_key("object_top", access=Access.WRITE)
        self.blackboard.register_key("goal", access=Access.WRITE)

    def update(self) -> Status:
        pose = np.asarray(self.blackboard.marker_pose)
        normal = pose[:3, 2].copy()
        normal[2] = 0.0
        n = float(np.linalg.norm(normal))
        if n < 0.5:  # the marker faces up or down: it is not on a side face
            return self.failure(f"marker normal {np.round(pose[:3, 2], 2).tolist()} is not "
                                "horizontal; expected a marker on a side face")
        normal /= n
        centre = pose[:3, 3] - normal * (self.size[0] / 2)
        top = centre - np.array([0.0, 0.0, self.size[2] / 2])
        self.blackboard.object_top = top
        self.blackboard.goal = Goal(tuple(top - [0.0, 0.0, self.clearance]), label="above")
        ctx = self.ctx
        if ctx.robot.is_simulated:  # evaluation only: compare with the simulator's truth
            name = ctx.scenario.targets["object"]
            true_top = ctx.robot.object_position(name) - [0.0, 0.0, self.size[2] / 2]
            error = float(np.linalg.norm(top - true_top))
            ctx.extra_summary["detection_error_m"] = round(error, 4)
            ctx.say(f"{self.name}: object top at {np.round(top, 3).tolist()} "
                    f"(ground truth error {error * 100:.1f} cm)")
        return Status.SUCCESS


class SearchTurn(MissionBehaviour):
    """Turn the base in place at ``rate`` rad/s (RUNNING) to look for the marker; FAILURE
    with the reason after ``timeout`` simulated seconds."""

    records_subtask = False
    moves_robot = True

    def __init__(self, name: str, ctx: MissionContext, rate: float, timeout: float,
                 marker_ids: list[int]) -> None:
        super().__init__(name, ctx)
        self.rate, self.timeout, self.marker_ids = rate, timeout, marker_ids
        self.turned = 0.0
        self.search_start: float | None = None

    def update(self) -> Status:
        ctx = self.ctx
        if self.search_start is None:
            self.search_start = ctx.time
            ctx.say(f"{self.name}: marker {self.marker_ids} not in view, turning to look")
        if ctx.time - self.search_start > self.timeout:
            ctx.halt()
            return self.failure(f"marker {self.marker_ids} not detected after searching "
                                f"{self.timeout:.0f} s (turned {math.degrees(self.turned):.0f}"
                                " deg)")
        ctx.command_whole(np.array([0.0, self.rate, 0.0, 0.0, 0.0, 0.0]))
        self.turned += self.rate * ctx.dt
        return Status.RUNNING

