"""Honest mission outcomes: judge a pick-and-place run by where the objects really are.

A mission's own behaviours only know what the robot estimates (dead reckoning, detections).
:class:`ObjectMonitor` reads the simulator's ground truth (``RobotInterface.object_position``
and ``object_yaw``, simulators only) to *judge* the run, never to control it:

* every object the mission placed must end within ``place_tolerance`` (m, x-y) of its target;
* no object may have been moved by more than ``push_tolerance`` (m, x-y) while the robot was
  not carrying it (in the cup or on its platform): the base or the arm pushed it.

The monitor samples the objects once per control tick. A period "not carried" starts when
the object is first seen free (at the start, or after the cup released it and it settled);
its displacement is the largest x-y distance from where the period started.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from taskprio.interface import NotAvailableError, RobotInterface
from taskprio.robots.params import TurtlebotParams

__all__ = ["ObjectMonitor", "ObjectTrack", "PlacedTarget"]


@dataclass(frozen=True)
class PlacedTarget:
    """Where a mission puts an object: a world x-y point (``frame="world"``) or a point of
    the base frame ``R`` (``frame="base"``, the robot's platform), and the tolerance, m."""

    name: str
    xy: tuple[float, float]
    tolerance: float
    frame: str = "world"


@dataclass
class ObjectTrack:
    """What one object did during the run (ground truth, x-y in the world, m)."""

    name: str
    start: np.ndarray
    anchor: tuple[float, float] | None = None  #: where the current free period began
    max_pushed: float = 0.0  #: largest displacement within any free period
    pushed_path: float = 0.0  #: x-y path length while free
    last: tuple[float, float] | None = None  #: where it was at the last sample
    settle_until: float = -math.inf
    periods: list[float] = field(default_factory=list)


class ObjectMonitor:
    """Ground-truth bookkeeping of every object, for the summary and the success test.

    Args:
        robot: a simulated robot (``is_simulated``); with a real robot the monitor records
            nothing and :meth:`judge` passes (the mission's own success stands).
        names: the objects to watch.
        params: robot parameters (the platform, to tell an object riding on it).
        settle_s: after a release, the object may still move this long (falling, sliding
            onto its place) before a free period starts, s.
    """

    def __init__(self, robot: RobotInterface, names: list[str], params: TurtlebotParams,
                 settle_s: float = 0.5) -> None:
        self.robot = robot
        self.params = params
        self.settle_s = settle_s
        self.enabled = bool(robot.is_simulated)
        self.tracks: dict[str, ObjectTrack] = {}
        self._was_held: str | None = None
        if self.enabled:
            try:
                for n in names:
                    x, y = np.asarray(robot.object_position(n), dtype=float).tolist()[:2]
                    self.tracks[n] = ObjectTrack(n, np.array([x, y]), anchor=(x, y),
                                                 last=(x, y), periods=[0.0])
            except (NotAvailableError, KeyError):  # a robot without object ground truth
                self.enabled = False
                self.tracks.clear()

    def carried(self, name: str) -> bool:
        """Whether the robot carries ``name`` now: in the cup, or on the platform."""
        if self.robot.held_object == name:
            return True
        return self._on_platform(np.asarray(self.robot.object_position(name), dtype=float),
                                 self.robot.ground_truth_pose())

    def _on_platform(self, pos: np.ndarray, base_pose: np.ndarray) -> bool:
        """Whether an object at ``pos`` rides on the platform of the base at ``base_pose``."""
        x, y, th = np.asarray(base_pose, dtype=float).tolist()
        px, py, pz = np.asarray(pos, dtype=float).tolist()
        return self._on_platform_floats(px, py, pz, x, y, th)

    def _on_platform_floats(self, px: float, py: float, pz: float,
                            x: float, y: float, th: float) -> bool:
        """:meth:`_on_platform` of an object at ``(px, py, pz)`` and a base at ``(x, y, th)``
        (m, rad), on floats: every tick."""
        p = self.params
        c, s = math.cos(th), math.sin(th)
        dx, dy = px - x, py - y
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        margin = 0.03
        return (abs(lx - p.platform_x) <= 0.5 * p.platform_size[0] + margin
                and abs(ly - p.platform_y) <= 0.5 * p.platform_size[1] + margin
                and pz < -p.platform_height + 0.01)

    def sample(self, time: float) -> None:
        """Record the objects' state (once per control tick)."""
        if not self.enabled:
            return
        try:
            self._sample(time)
        except (NotAvailableError, KeyError):  # ground truth went away: judge nothing
            self.enabled = False

    def _sample(self, time: float) -> None:
        held = self.robot.held_object
        if self._was_held is not None and held != self._was_held \
                and self._was_held in self.tracks:
            self.tracks[self._was_held].settle_until = time + self.settle_s
        self._was_held = held
        base_pose = None  # read once per sample, and only when needed
        for name, tr in self.tracks.items():
            # carried(name), with each object's position read once, on floats
            pos = None
            carried = held == name
            if not carried:
                pos = _floats(self.robot.object_position(name))
                if base_pose is None:
                    base_pose = _floats(self.robot.ground_truth_pose())
                carried = self._on_platform_floats(*pos, *base_pose)
            if carried or time < tr.settle_until:
                tr.anchor = None
                tr.last = None
                continue
            p = (pos[0], pos[1])
            last = tr.last
            if last == p:  # it did not move: nothing to add (the common case)
                continue
            if tr.anchor is None:
                tr.anchor = p
                tr.periods.append(0.0)
            if last is not None:
                tr.pushed_path += float(np.hypot(p[0] - last[0], p[1] - last[1]))
            tr.last = p
            anchor = tr.anchor
            d = float(np.hypot(p[0] - anchor[0], p[1] - anchor[1]))
            tr.max_pushed = max(tr.max_pushed, d)
            if tr.periods:
                tr.periods[-1] = max(tr.periods[-1], d)

    def target_xy(self, target: PlacedTarget) -> np.ndarray:
        """The target in the world (a platform target follows the true base pose)."""
        if target.frame == "world":
            return np.asarray(target.xy, dtype=float)
        x, y, th = (float(v) for v in self.robot.ground_truth_pose())
        c, s = math.cos(th), math.sin(th)
        bx, by = target.xy
        return np.array([x + c * bx - s * by, y + s * bx + c * by])

    def judge(self, placed: list[PlacedTarget], push_tolerance: float
              ) -> tuple[str, dict[str, object]]:
        """``(failure reason or "", summary entries)`` at the end of the run.

        Summary entries: ``objects`` (per object: final position and yaw, ``pushed_m`` the
        largest displacement while not carried, ``pushed_path_m``, ``placed_error_m`` and
        ``place_tolerance_m`` when the mission placed it) and ``push_tolerance_m``.
        """
        if not self.enabled:
            return "", {}
        placed_by_name = {t.name: t for t in placed}
        objects: dict[str, object] = {}
        reasons: list[str] = []
        for name, tr in self.tracks.items():
            pos = np.asarray(self.robot.object_position(name), dtype=float)
            entry: dict[str, object] = {
                "final_position": [round(float(v), 4) for v in pos],
                "final_yaw": _object_yaw(self.robot, name),
                "pushed_m": round(tr.max_pushed, 4),
                "pushed_path_m": round(tr.pushed_path, 4),
            }
            t = placed_by_name.get(name)
            if t is not None:
                err = float(np.hypot(*(pos[:2] - self.target_xy(t))))
                entry["placed_error_m"] = round(err, 4)
                entry["place_tolerance_m"] = t.tolerance
                if err > t.tolerance:
                    reasons.append(f"object {name!r} ended {err * 100:.1f} cm from its place "
                                   f"target (tolerance {t.tolerance * 100:.1f} cm)")
            # The placed object's own settling counts in its placing error; any other free
            # motion is a push.
            pushed = max(tr.periods) if tr.periods else 0.0
            if pushed > push_tolerance:
                reasons.append(f"object {name!r} was pushed {pushed * 100:.1f} cm while not "
                               f"held (tolerance {push_tolerance * 100:.1f} cm)")
            objects[name] = entry
        return "; ".join(reasons), {"objects": objects, "push_tolerance_m": push_tolerance}


def _floats(values: object) -> list[float]:
    """``values`` (a vector) as Python floats: ``tolist()`` of a float array, the cheap case
    of every tick."""
    if type(values) is np.ndarray and values.dtype == np.float64:
        return values.tolist()
    return np.asarray(values, dtype=float).tolist()


def _object_yaw(robot: RobotInterface, name: str) -> float | None:
    """The object's true yaw about the world z axis (rad), where the simulator tells it."""
    if hasattr(robot, "object_yaw"):
        return round(float(robot.object_yaw(name)), 4)
    if hasattr(robot, "object_pose"):
        R = np.asarray(robot.object_pose(name))[:3, :3]
        return round(math.atan2(float(R[1, 0]), float(R[0, 0])), 4)
    return None


def placed_targets(scenario, params: TurtlebotParams) -> list[PlacedTarget]:  # type: ignore[no-untyped-def]
    """Where ``scenario``'s mission puts objects: its registry record's ``placed_targets``
    (F: on the robot's platform) or, by default, on the floor at ``targets.place`` (G, H);
    tolerance ``targets.place_tolerance`` (default 0.02 m)."""
    from .registry import UnknownMissionError, get_mission

    try:
        custom = get_mission(scenario.name).placed_targets
    except UnknownMissionError:  # a scenario built in code for a mission since removed
        custom = None
    if custom is not None:
        return custom(scenario, params)
    t = scenario.targets
    if "place" in t and "object" in t:
        return [PlacedTarget(t["object"], tuple(t["place"]),
                             float(t.get("place_tolerance", 0.02)))]
    return []


def platform_targets(scenario, params: TurtlebotParams) -> list[PlacedTarget]:  # type: ignore[no-untyped-def]
    """``targets.object`` on the robot's platform (mission F)."""
    t = scenario.targets
    tol = float(t.get("place_tolerance", 0.02))
    return [PlacedTarget(t["object"], (params.platform_x, params.platform_y), tol, "base")]
