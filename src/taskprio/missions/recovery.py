"""Mission I's base recoveries, below the navigator's planning and DWA driving:

* :class:`BackOut`: the named recovery when the DWA is stuck with no room to turn in place
  (boxed in): reverse along the way the base came (its trail) until it can turn;
* :class:`BackAway`: after placing, reverse away from the box just put down, back to the
  standoff the base came from, so that it can turn and leave;
* :class:`BaseGuard`: the last resort of whole-robot motions: stop the base (the arm goes
  on) when its command would bring the footprint within a centimetre or two of what the
  lidar sees. The base-clearance task of the controller keeps the base off walls first
  (:class:`~taskprio.tasks.BaseClearanceTask`); the guard catches what it cannot (a scan
  point that appears between two steps, a stale estimate).

Both read the footprint's clearance from the DWA (:meth:`DynamicWindow.arc_clearance`,
:meth:`DynamicWindow.turn_clearance`); poses and points are in the SLAM map frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from py_trees.common import Status

from taskprio.navigation import DynamicWindow

from .behaviours import MissionBehaviour
from .context import MissionContext

if TYPE_CHECKING:
    from .navigator import Navigator

__all__ = ["BackAway", "BackOut", "BaseGuard"]


class BackOut:
    """Backing out when boxed in: the trail of the way the base came and the reverse
    commands along it.

    Attributes:
        trail: SLAM positions every 5 cm (newest last), at most :attr:`trail_length`.
        backoff_speed: reverse speed, m/s.
        backoff_distance: the farthest it backs out at a time, m.
        max_backoffs: back-outs per path.
        room_margin: the clearance of a full turn in place it backs out to (m; more than
            the DWA's margins, since the base moves a little as it turns).
        hard_margin: the DWA's hard margin (m): boxed in below it.
        count: back-outs on the current path.
    """

    def __init__(self, dwa: DynamicWindow, say: Callable[[str], None],
                 hard_margin: float) -> None:
        self.dwa = dwa
        self.say = say
        self.hard_margin = float(hard_margin)
        self.trail: list[np.ndarray] = []
        self.trail_length = 300
        self.backoff_speed, self.backoff_distance, self.max_backoffs = 0.1, 2.5, 2
        self.room_margin = 0.08
        self.count = 0
        self._way: list[np.ndarray] | None = None
        self._backed = 0.0
        self._last: np.ndarray | None = None

    @property
    def active(self) -> bool:
        """Whether the base is backing out now."""
        return self._way is not None

    def record(self, pose: np.ndarray) -> None:
        """Add the base position to the trail (when 5 cm or more from the last point)."""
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

    def start(self, pose: np.ndarray, obstacles: np.ndarray, why: str) -> bool:
        """Begin backing out along the trail (``why``: the DWA's message, for the event):
        until the base has room to turn in place, at most :attr:`backoff_distance`; at most
        :attr:`max_backoffs` times per path. ``False`` (the stuck stands) when there is no
        trail or the way back is not clear either."""
        if self.count >= self.max_backoffs:
            return False
        way = [p for p in reversed(self.trail) if float(np.linalg.norm(p - pose[:2])) > 0.03]
        # Beyond the trail's end (or without one): straight back.
        last = way[-1] if way else pose[:2]
        way.append(last - 0.3 * np.array([math.cos(pose[2]), math.sin(pose[2])]))
        self._way = way
        self._backed = 0.0
        if self._reverse_command(pose, obstacles) is None:
            self._way = None
            return False
        self.count += 1
        self.say(f"boxed in ({why}): backing out along the way it came, "
                 f"up to {self.backoff_distance:.2f} m")
        return True

    def step(self, pose: np.ndarray, obstacles: np.ndarray) -> tuple[float, float] | None:
        """The next reverse command ``(v, w)``, or ``None`` when backing out is over (room
        to turn, as far as it goes, or the end of the way): then the caller plans again."""
        assert self._way is not None
        if self._last is not None:
            self._backed += float(np.linalg.norm(pose[:2] - self._last))
        self._last = pose[:2].copy()
        cmd = None
        if (self._backed < self.backoff_distance
                and self.turn_room(pose, obstacles) < self.room_margin
                and not (len(self._way) == 1
                         and float(np.linalg.norm(self._way[0] - pose[:2])) < 0.03)):
            cmd = self._reverse_command(pose, obstacles)
        if cmd is None:
            self.say(f"backed out {self._backed:.2f} m")
            self.cancel()
        return cmd

    def cancel(self) -> None:
        """Stop backing out (the count of back-outs stays)."""
        self._way = None
        self._last = None

    def _reverse_command(self, pose: np.ndarray, obstacles: np.ndarray
                         ) -> tuple[float, float] | None:
        """The reverse command towards the next trail point whose next second keeps the
        footprint clear (not closer than the hard margin, or than it is now), or None."""
        assert self._way is not None
        while len(self._way) > 1 and float(np.linalg.norm(self._way[0] - pose[:2])) < 0.12:
            self._way.pop(0)
            # The trail keeps only the way not yet backed over (what came before it).
            self.trail = list(reversed(self._way))
        target = self._way[0]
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


class BaseGuard:
    """The last resort of whole-robot motions (pick, place, turns): ``zeta`` with the base
    stopped (``v = w = 0``, the arm's rates kept) when the next :attr:`horizon` s of its
    arc would bring the footprint closer than :attr:`margin` to what the lidar sees and
    closer than it is now. The arm then reaches as far as it can, or the motion times out
    with a named failure: never a wall touched.

    Args:
        dwa: the navigator's DWA (its footprint clearance checks).
        pose: the estimated base pose ``[x, y, theta]``.
        scan: the latest scan's points (map frame, ``n x 2``).
        say: where the event goes.

    Attributes:
        margin: the least clearance, m.
        horizon: how far ahead a command is checked, s.
        stops: how many times it stopped the base (once per stretch of stopping).
    """

    def __init__(self, dwa: DynamicWindow, pose: Callable[[], np.ndarray],
                 scan: Callable[[], np.ndarray], say: Callable[[str], None]) -> None:
        self.dwa, self.pose, self.scan, self.say = dwa, pose, scan, say
        self.margin, self.horizon = 0.015, 0.3
        self.stops = 0
        self._guarding = False

    def __call__(self, zeta: np.ndarray) -> np.ndarray:
        v, w = float(zeta[0]), float(zeta[1])
        if v == 0.0 and w == 0.0:
            return zeta
        pose = self.pose()
        scan = self.scan()
        ahead = self.dwa.arc_clearance(pose, scan, v, w, self.horizon, steps=6)
        if ahead >= self.margin:
            self._guarding = False
            return zeta
        now = self.dwa.turn_clearance(pose, scan, 0.0)
        if ahead >= now - 1e-3:  # moving away from it
            return zeta
        if not self._guarding:
            self._guarding = True
            self.stops += 1
            self.say(f"base stopped short of an obstacle: {ahead * 100:.1f} cm ahead "
                     f"({now * 100:.1f} cm now); the arm goes on alone")
        out = np.array(zeta, dtype=float)
        out[:2] = 0.0
        return out


class BackAway(MissionBehaviour):
    """After placing: reverse the base straight away from the place until it stands
    ``distance`` from it (the standoff it came from), so that it can turn and leave.

    The whole-robot motion to the place leaves the base about a cup's reach from the
    place, where the box now stands: turning in place there would sweep the platform into
    the box (or, in a corner, the body into a wall), and the DWA only drives forwards. The
    way back is the way the base came; each command is checked ahead (1 s of its arc keeps
    the footprint the DWA's hard margin from the scan and the known boxes, or no closer
    than it is). Always SUCCESS: where the way back is blocked it says so and stops, and
    the navigator's own recoveries take over.

    Args:
        place: the place location (world x-y, m), computed when the behaviour starts.
        nav: the navigator (obstacles, DWA clearance checks, hard margin).
        distance: the distance from the place to back away to, m.
        speed: reverse speed, m/s.
        most: the farthest it reverses, m.
    """

    moves_robot = True

    def __init__(self, name: str, ctx: MissionContext, place: Callable[[], np.ndarray],
                 nav: Navigator, distance: float, speed: float = 0.1,
                 most: float = 0.5) -> None:
        super().__init__(name, ctx)
        self.place, self.nav = place, nav
        self.distance, self.speed, self.most = float(distance), float(speed), float(most)
        self.timeout = self.motion_timeout(None)

    def initialise(self) -> None:
        super().initialise()
        self.xy = np.asarray(self.place(), dtype=float)[:2].copy()
        self.start = self.ctx.base_pose[:2].copy()

    def update(self) -> Status:
        ctx, nav = self.ctx, self.nav
        pose = ctx.base_pose
        d = self.xy - pose[:2]
        gap = float(np.hypot(*d))
        backed = float(np.hypot(*(pose[:2] - self.start)))
        if gap >= self.distance - 0.01 or backed >= self.most:
            ctx.halt()
            self.final_error = max(0.0, self.distance - gap)
            return Status.SUCCESS
        if ctx.time - self.start_time > self.timeout:
            ctx.halt()
            ctx.say(f"{self.name}: stopped after {self.timeout:.0f} s, {gap:.2f} m from the "
                    "place")
            return Status.SUCCESS
        # Reversing: the front keeps facing the place, the rear leads away from it.
        err = math.remainder(math.atan2(d[1], d[0]) - pose[2], 2 * math.pi)
        w_max = nav.dwa.w_max
        obstacles = nav.obstacles()
        now = nav.dwa.turn_clearance(pose, obstacles, 0.0)
        floor = min(nav.hard_margin, now) - 1e-3
        for w in (float(np.clip(1.5 * err, -w_max, w_max)), 0.0):
            v = -self.speed * max(0.2, math.cos(err)) if abs(err) < 1.2 else -0.02
            if nav.dwa.arc_clearance(pose, obstacles, v, w, 1.0) >= floor:
                ctx.command_whole(np.array([v, w, 0.0, 0.0, 0.0, 0.0]))
                return Status.RUNNING
        ctx.halt()
        ctx.say(f"{self.name}: no clear way back, {gap:.2f} m from the place")
        self.final_error = max(0.0, self.distance - gap)
        return Status.SUCCESS
