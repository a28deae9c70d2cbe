"""Dynamic Window Approach: the local controller that follows a global path.

Every control period :meth:`DynamicWindow.step` samples forward speeds and yaw rates
reachable within one period from the current ones (the *dynamic window*, bounded by the
Kobuki's speed and acceleration limits of :mod:`taskprio.robots.params`), rolls each pair
out as a circular arc over ``horizon`` seconds, drops arcs that bring the footprint (the
body disc and the platform behind it, covered by discs: :meth:`Footprint.circles
<taskprio.navigation.footprint.Footprint.circles>`) closer than ``safety_margin`` to any
point of the latest scan, and scores the rest:

* **heading**: how well the arc's final heading points at a carrot ``lookahead`` metres
  ahead on the path (or nearer, where the straight line to it would take the body closer
  than ``safety_margin`` to the scan: a carrot round a corner made the base cut the corner
  and stop at the obstacle there),
* **clearance**: the arc's smallest distance to the scan points (capped),
* **progress**: how much closer the arc's end is to the carrot,
* **velocity**: forward speed (prefer moving),
* less a penalty for arcs that come closer than ``comfort_margin`` (a margin the robot
  keeps where it can, without being stopped where the path passes closer).

At the end of the path it stops within ``goal_tolerance`` and, if a goal heading was given,
turns in place to it. It reports :attr:`DwaStatus.STUCK` (and commands zero) when no arc is
admissible or when the remaining path length has not shrunk by ``min_progress`` in
``stuck_time`` seconds (nor the heading error to the carrot by ``min_turn_progress``,
which a turn in place towards a path behind the robot reduces); the caller then replans
or gives up.

Frames: poses ``(x, y, theta)`` in the map frame (m, rad; theta about the map z axis, so
a positive yaw rate turns from x towards y), velocities ``(v, w)`` in m/s and rad/s.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from taskprio.interface import LaserScan
from taskprio.navigation.scan_matching import ScanMatchError, scan_points
from taskprio.robots.params import TURTLEBOT, TurtlebotParams
from taskprio.validation import check_vector

__all__ = ["DwaCommand", "DwaConfig", "DwaStatus", "DynamicWindow"]


class DwaStatus(enum.Enum):
    """What :meth:`DynamicWindow.step` found."""

    MOVING = "moving"
    GOAL_REACHED = "goal_reached"
    STUCK = "stuck"


@dataclass(frozen=True)
class DwaCommand:
    """One DWA decision: the velocity to command now and why.

    Attributes:
        v, w: forward speed (m/s) and yaw rate (rad/s), finite and within the limits.
        status: moving, goal reached (v = w = 0) or stuck (v = w = 0).
        clearance: smallest predicted distance of the footprint to the scan along the
            chosen arc, m (inf without obstacles within ``DwaConfig.clearance_cap``).
        message: why the robot is stuck (empty otherwise).
    """

    v: float
    w: float
    status: DwaStatus
    clearance: float = math.inf
    message: str = ""


@dataclass(frozen=True)
class DwaConfig:
    """Tuning of :class:`DynamicWindow` (SI units)."""

    dt: float = 0.1
    horizon: float = 1.6
    rollout_steps: int = 16
    v_samples: int = 11
    w_samples: int = 21
    #: Clearance the footprint must keep from the scan (arcs that come closer are not
    #: admissible), m.
    safety_margin: float = 0.05
    #: Clearance it should keep: arcs that come closer than this score up to
    #: ``weight_comfort`` less (a hard 3 cm alone left the body 2-3 cm from the walls in
    #: mission I; a hard 6 cm stopped the robot where the planned path passes closer).
    comfort_margin: float = 0.10
    weight_comfort: float = 1.5
    #: Without progress for this long (s), the comfort margin shrinks to the safety margin
    #: over as long again: where the path squeezes between two obstacles closer than the
    #: comfort margin, every arc into the gap scored below standing, and the base crept to
    #: a halt in front of it (a cluttered test path OMPL gives about one time in thirty).
    comfort_patience: float = 1.5
    clearance_cap: float = 0.4
    lookahead: float = 0.5
    goal_tolerance: float = 0.05
    yaw_tolerance: float = 0.05
    weight_heading: float = 1.0
    weight_clearance: float = 0.5
    weight_progress: float = 1.5
    weight_velocity: float = 0.3
    stuck_time: float = 6.0
    min_progress: float = 0.05
    #: Turning in place counts as progress when the heading error to the carrot shrinks
    #: by this much, rad.
    min_turn_progress: float = 0.15
    #: Heading error to the carrot below which the base counts as heading along the path
    #: (fast arcs then aim past their own end, and the final approach brakes to the
    #: goal instead of creeping), rad.
    aligned_heading: float = 0.35
    #: Rotate to the path first (``None``: off): while the heading error to the carrot
    #: is above this (rad), the base moves no faster than ``rotate_speed`` (m/s), turning
    #: towards the path where that is admissible (braking to it where it is not yet).
    #: A camera that looks ahead then sees the way before the base drives it: on a robot
    #: whose depth camera is its only sensor of low obstacles, a wide arc round a corner
    #: swept the platform into a box beside it that the camera had never had in view.
    rotate_heading: float | None = None
    rotate_speed: float = 0.02
    #: At rest and choosing to stay at rest this long (s), the base is stuck: nothing
    #: changes while it stands (the same pose, the same scan), so the choice repeats.
    still_time: float = 1.0


class DynamicWindow:
    """DWA path follower (see the module docstring).

    Args:
        params: robot parameters: footprint radius, speed and acceleration limits, lidar.
        config: tuning.
        max_linear_velocity, max_angular_velocity: tighter speed limits (m/s, rad/s) if
            wanted; never above the robot's.
        footprint: discs ``(x, y, radius)`` in the base frame (m) that cover the robot;
            default the body disc and the platform's two discs from ``params``.
    """

    def __init__(
        self,
        params: TurtlebotParams = TURTLEBOT,
        config: DwaConfig | None = None,
        max_linear_velocity: float | None = None,
        max_angular_velocity: float | None = None,
        footprint: np.ndarray | None = None,
    ) -> None:
        from taskprio.navigation.footprint import Footprint

        self.params = params
        self.config = config or DwaConfig()
        self.radius = float(params.body_radius)
        circles = Footprint(params).circles() if footprint is None else footprint
        self.footprint = np.asarray(circles, dtype=float).reshape(-1, 3)
        if not (len(self.footprint) and np.all(np.isfinite(self.footprint))
                and np.all(self.footprint[:, 2] > 0)):
            raise ValueError(f"footprint must be n >= 1 discs (x, y, radius > 0), got "
                             f"{self.footprint.tolist()}")
        self.v_max = min(params.max_linear_velocity, max_linear_velocity or math.inf)
        self.w_max = min(params.max_angular_velocity, max_angular_velocity or math.inf)
        self.a_v = float(params.max_linear_acceleration)
        self.a_w = float(params.max_angular_acceleration)
        if not (self.v_max > 0 and self.w_max > 0 and self.a_v > 0 and self.a_w > 0):
            raise ValueError(
                f"speed and acceleration limits must be positive, got v_max={self.v_max}, "
                f"w_max={self.w_max}, a_v={self.a_v}, a_w={self.a_w}"
            )
        self._sensor = (params.lidar_x, 0.0, 0.0)
        self._path = np.zeros((0, 2))
        self._goal_yaw: float | None = None
        self._velocity = np.zeros(2)
        self._index = 0
        self._cum = np.zeros(1)
        self._best_remaining = math.inf
        self._best_facing = math.inf
        self._best_time = 0.0
        self._still_since: float | None = None
        self._time = 0.0
        self._turn_sign = 0
        self.cannot_turn_at_goal = False

    # ------------------------------------------------------------------ path
    def set_path(self, path: np.ndarray, goal_yaw: float | None = None) -> None:
        """Follow ``path`` (``n x 2`` map waypoints, n >= 1) and end at ``goal_yaw`` (rad,
        ``None``: any heading). Resets the stuck detector, keeps the current velocity."""
        p = np.asarray(path, dtype=float).reshape(-1, 2)
        if len(p) == 0 or not np.all(np.isfinite(p)):
            raise ValueError(f"path must be n >= 1 finite (x, y) waypoints, got shape {p.shape}")
        if goal_yaw is not None and not math.isfinite(goal_yaw):
            raise ValueError(f"goal_yaw must be finite, got {goal_yaw!r}")
        self._path = p
        self._goal_yaw = goal_yaw
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        self._cum = np.concatenate([[0.0], np.cumsum(seg)])
        self._index = 0
        self._best_remaining = math.inf
        self._best_facing = math.inf
        self._best_time = self._time
        self._turn_sign = 0
        self._still_since = None
        #: Whether the last STUCK was at the goal, unable to turn to ``goal_yaw`` either
        #: way (the spot has no room to turn: another spot is the way out, not backing).
        self.cannot_turn_at_goal = False

    @property
    def path_index(self) -> int:
        """Index of the waypoint the robot was last projected on."""
        return self._index

    def reset_velocity(self, v: float = 0.0, w: float = 0.0) -> None:
        """Tell the controller the base's current velocity (e.g. after a stop)."""
        self._velocity = np.array([float(v), float(w)])

    # ------------------------------------------------------------------ control
    def step(self, pose: object, scan: LaserScan | np.ndarray | None) -> DwaCommand:
        """One control period: the command for the base at ``pose`` given the latest scan
        (a :class:`LaserScan` taken at ``pose``, or obstacle points ``n x 2`` already in the
        map frame, or ``None`` for none).

        Raises:
            ValueError: non-finite pose; RuntimeError: no path set.
        """
        x = check_vector("pose", pose, 3, ("x", "y", "theta"))
        if len(self._path) == 0:
            raise RuntimeError("DynamicWindow.step called before set_path")
        cfg = self.config
        self._time += cfg.dt
        obstacles = self._obstacles(x, scan)
        tree = cKDTree(obstacles) if len(obstacles) else None

        remaining = self._remaining(x[:2])
        goal = self._path[-1]
        to_goal = float(np.linalg.norm(goal - x[:2]))
        if to_goal <= cfg.goal_tolerance or (self._index == len(self._path) - 1
                                               and to_goal <= 2 * cfg.goal_tolerance
                                               and self._velocity[0] < 0.05):
            return self._finish(x, tree)

        # Progress is a shorter way left or, turning in place towards the path (after a
        # replan behind the robot), a smaller heading error to the carrot.
        carrot, carrot_along = self._visible_carrot(x, tree)
        ahead = carrot - x[:2]
        facing = (abs(float(_wrap(math.atan2(ahead[1], ahead[0]) - x[2])))
                  if float(np.hypot(*ahead)) > cfg.goal_tolerance else 0.0)
        if (remaining < self._best_remaining - cfg.min_progress
                or facing < self._best_facing - cfg.min_turn_progress):
            self._best_remaining, self._best_time = min(remaining, self._best_remaining), self._time
            self._best_facing = facing
        elif self._time - self._best_time > cfg.stuck_time:
            return self._stuck(f"no progress along the path for {cfg.stuck_time} s "
                               f"({remaining:.2f} m left)")

        v0, w0 = self._velocity
        vs = np.linspace(max(0.0, v0 - self.a_v * cfg.dt), min(self.v_max, v0 + self.a_v * cfg.dt),
                         cfg.v_samples)
        ws = np.linspace(max(-self.w_max, w0 - self.a_w * cfg.dt),
                         min(self.w_max, w0 + self.a_w * cfg.dt), cfg.w_samples)
        vv, ww = (a.reshape(-1) for a in np.meshgrid(vs, ws, indexing="ij"))
        traj = _rollout(x, vv, ww, cfg.horizon, cfg.rollout_steps)  # m x k x 3
        if tree is not None:
            steps = self._clearance(tree, traj)
            clear = steps.min(axis=1)
            now_clear = float(self._clearance(tree, x[None, None, :])[0, 0])
            # Admissible (Fox et al. 1997): the robot can brake to a stop before the arc
            # first comes closer than the safety margin.
            hits = steps < cfg.safety_margin
            step_t = cfg.horizon / cfg.rollout_steps
            t_hit = (np.argmax(hits, axis=1) + 1) * step_t
            free_dist = np.where(hits.any(axis=1), vv * t_hit, np.inf)
            admissible = vv ** 2 / (2.0 * self.a_v) + 0.02 <= free_dist
            # Turning in place: the platform sweeps round; it must stay clear until the
            # turn can be stopped.
            t_stop = np.abs(ww) / self.a_w + cfg.dt
            turn_free = np.where(hits.any(axis=1), t_hit, np.inf) > t_stop
            admissible |= (vv == 0.0) & (now_clear >= cfg.safety_margin) & turn_free
        else:
            clear = np.full(len(vv), np.inf)
            now_clear = math.inf
            admissible = np.ones(len(vv), dtype=bool)
        if now_clear < cfg.safety_margin:
            # Already inside the margin: accept arcs that do not get closer.
            admissible = clear >= now_clear - 1e-3
        if cfg.rotate_heading is not None and facing > cfg.rotate_heading:
            slow = vv <= max(cfg.rotate_speed, float(vs[0])) + 1e-9
            if (slow & admissible).any():
                admissible = admissible & slow
        if not admissible.any() and v0 > 0.0:
            # Moving and every arc comes too close: brake as hard as the limits allow.
            v = max(0.0, v0 - self.a_v * cfg.dt)
            w = float(np.clip(0.0, w0 - self.a_w * cfg.dt, w0 + self.a_w * cfg.dt))
            self._velocity = np.array([v, w])
            return DwaCommand(v, w, DwaStatus.MOVING, float(now_clear))
        if not admissible.any():
            return self._stuck(f"no collision-free velocity (clearance {now_clear:.3f} m)",
                               now_clear)

        end = traj[:, -1, :]
        # Each arc aims at the carrot ``lookahead`` ahead or, if it ends beyond that (a
        # fast arc), at the path point a little past where it ends: aiming all arcs at the
        # near carrot scored every arc faster than lookahead / horizon (0.31 m/s) as
        # pointing away from the path, which held the robot to that speed.
        # Only once the base heads along the path (turning round to it, the near carrot
        # keeps it turning in place rather than driving a wide arc).
        aligned = facing < cfg.aligned_heading
        near = carrot_along < cfg.lookahead - 1e-9  # the way bends round an obstacle
        aim = (self._carrot(x[:2], np.maximum(cfg.lookahead, vv * cfg.horizon + 0.2))
               if aligned and not near else np.broadcast_to(carrot, (len(vv), 2)))
        bearing = np.arctan2(aim[:, 1] - end[:, 1], aim[:, 0] - end[:, 0])
        err = np.abs(_wrap(bearing - end[:, 2]))
        dist_end = np.linalg.norm(aim - end[:, :2], axis=1)
        if dist_end.min() < 1e-6 or np.linalg.norm(carrot - x[:2]) < cfg.lookahead * 0.5:
            err = np.where(dist_end < 0.02, 0.0, err)
        # Progress towards a point beyond the fastest arc's end (towards the steering
        # carrot, arcs that overshoot it would score less).
        reach = max(self.v_max * cfg.horizon, 1e-9)
        far = (self._carrot(x[:2], max(cfg.lookahead, reach + 0.2)) if aligned and not near
               else carrot)
        progress = (np.linalg.norm(far - x[:2])
                    - np.linalg.norm(far - end[:, :2], axis=1)) / reach
        final = aligned and remaining < reach + 0.2
        if final:
            # The final approach: an arc that passes through the goal points the right way
            # and makes all the progress there is (the robot stops there; the braking
            # rule below keeps it from overshooting). Judged by where it ends, it would
            # point away from the goal, and the robot would creep the last stretch at
            # distance / horizon.
            to = np.linalg.norm(traj[:, :, :2] - goal, axis=2)
            closest = to.min(axis=1)
            err = np.where(closest <= cfg.goal_tolerance, 0.0, err)
            progress = np.maximum(progress, (to_goal - closest) / reach)
            if tree is not None:
                # Clearance (and comfort) up to the goal only: the base stops there, and
                # what a fast arc would pass beyond it (the object to pick, a wall) is
                # no reason to creep. Admissibility above still looks at the whole arc.
                upto = np.arange(to.shape[1])[None, :] <= np.argmin(to, axis=1)[:, None]
                clear = np.where(upto, steps, np.inf).min(axis=1)
        heading = 1.0 - err / math.pi
        clearance = np.minimum(clear, cfg.clearance_cap) / cfg.clearance_cap
        velocity = vv / self.v_max
        stalled = self._time - self._best_time - cfg.comfort_patience
        comfort = cfg.safety_margin + (cfg.comfort_margin - cfg.safety_margin) * min(
            max(1.0 - stalled / max(cfg.comfort_patience, 1e-9), 0.0), 1.0)
        span = max(comfort - cfg.safety_margin, 1e-9)
        intrusion = np.clip((comfort - clear) / span, 0.0, 1.0)
        score = (cfg.weight_heading * heading + cfg.weight_clearance * clearance
                 + cfg.weight_progress * progress + cfg.weight_velocity * velocity
                 - cfg.weight_comfort * intrusion)
        # Slow down towards the goal: no arc may overshoot the remaining distance. On the
        # final approach (where arcs through the goal score high) a rule, not a penalty:
        # the base must be able to stop within half the goal tolerance of the goal.
        stop_dist = vv ** 2 / (2 * self.a_v)
        if final:
            brakes = (vv * cfg.dt + stop_dist
                      <= max(to_goal - 0.5 * cfg.goal_tolerance, 0.0) + 1e-9)
            if not (brakes & admissible).any():  # too fast already: brake hardest
                brakes = vv <= vv.min() + 1e-9
            if (brakes & admissible).any():
                admissible = admissible & brakes
        score = np.where(stop_dist > to_goal + cfg.goal_tolerance, score - 1.0, score)
        score = np.where(admissible, score, -np.inf)
        best = int(np.argmax(score))
        v, w = float(vv[best]), float(ww[best])
        if v == 0.0 and w == 0.0 and v0 == 0.0 and w0 == 0.0:
            # At rest and choosing to stay: with the same pose and scan the same choice
            # comes again, so waiting out stuck_time only loses time.
            if self._still_since is None:
                self._still_since = self._time
            elif self._time - self._still_since >= cfg.still_time - 1e-9:
                return self._stuck(f"standing still for {cfg.still_time:.1f} s: no motion "
                                   f"scores above stopping ({remaining:.2f} m left)",
                                   now_clear)
        else:
            self._still_since = None
        self._velocity = np.array([v, w])
        return DwaCommand(v, w, DwaStatus.MOVING, float(clear[best]))

    def turn_clearance(self, pose: object, scan: LaserScan | np.ndarray | None,
                       sweep: float, step: float = 0.05) -> float:
        """Smallest distance of the footprint to the scan (a :class:`LaserScan` taken at
        ``pose`` or map points ``n x 2``) while the base turns in place from ``pose`` by
        ``sweep`` rad (positive: theta increasing), m; ``inf`` without obstacles. The
        platform sticks out behind the body, so a turn in place can hit what the body
        clears: check before turning (e.g. a camera sweep)."""
        x = check_vector("pose", pose, 3, ("x", "y", "theta"))
        if not math.isfinite(sweep):
            raise ValueError(f"sweep must be finite, got {sweep!r}")
        n = max(1, math.ceil(abs(sweep) / step))
        th = x[2] + sweep * np.arange(n + 1) / n
        poses = np.column_stack([np.full(n + 1, x[0]), np.full(n + 1, x[1]), th])
        return self._poses_clearance(x, scan, poses)

    def straight_clearance(self, pose: object, scan: LaserScan | np.ndarray | None,
                           distance: float, step: float = 0.02) -> float:
        """Smallest distance of the footprint to the scan (as in :meth:`turn_clearance`)
        while the base drives straight from ``pose`` by ``distance`` m (negative:
        backwards), m; ``inf`` without obstacles. The controller itself only drives
        forwards; a caller backing out of a dead end checks the way with this."""
        x = check_vector("pose", pose, 3, ("x", "y", "theta"))
        if not math.isfinite(distance):
            raise ValueError(f"distance must be finite, got {distance!r}")
        n = max(1, math.ceil(abs(distance) / step))
        d = distance * np.arange(n + 1) / n
        poses = np.column_stack([x[0] + d * math.cos(x[2]), x[1] + d * math.sin(x[2]),
                                 np.full(n + 1, x[2])])
        return self._poses_clearance(x, scan, poses)

    def arc_clearance(self, pose: object, scan: LaserScan | np.ndarray | None,
                      v: float, w: float, duration: float, steps: int = 10) -> float:
        """Smallest distance of the footprint to the scan (as in :meth:`turn_clearance`)
        while the base drives the arc of constant ``(v, w)`` (m/s, rad/s; ``v < 0``:
        backwards) from ``pose`` for ``duration`` s, m; ``inf`` without obstacles. The
        controller itself only drives forwards; a caller backing out checks its way with
        this."""
        x = check_vector("pose", pose, 3, ("x", "y", "theta"))
        for name, value in (("v", v), ("w", w), ("duration", duration)):
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value!r}")
        poses = _rollout(x, np.array([float(v)]), np.array([float(w)]), float(duration),
                         max(1, int(steps)))[0]
        return self._poses_clearance(x, scan, np.vstack([x, poses]))

    def _poses_clearance(self, x: np.ndarray, scan: LaserScan | np.ndarray | None,
                         poses: np.ndarray) -> float:
        obstacles = self._obstacles(x, scan)
        if len(obstacles) == 0:
            return math.inf
        return float(self._clearance(cKDTree(obstacles), poses[None])[0].min())

    # ------------------------------------------------------------------ helpers
    def _clearance(self, tree: cKDTree, poses: np.ndarray) -> np.ndarray:
        """Distance of the footprint at each pose (``m x k x 3``) to the nearest obstacle
        point, m (``m x k``)."""
        th = poses[..., 2:3]
        c, s = np.cos(th), np.sin(th)
        best = np.full(poses.shape[:2], np.inf)
        for cx, cy, r in self.footprint:
            centre = poses[..., :2] + np.concatenate([c * cx - s * cy, s * cx + c * cy], axis=-1)
            # Farther than the clearance cap does not change a decision (inf beyond it):
            # the bound keeps the queries cheap.
            d, _ = tree.query(centre.reshape(-1, 2),
                              distance_upper_bound=self.config.clearance_cap + r)
            best = np.minimum(best, d.reshape(poses.shape[:2]) - r)
        return best

    def _obstacles(self, pose: np.ndarray, scan: LaserScan | np.ndarray | None) -> np.ndarray:
        if scan is None:
            return np.zeros((0, 2))
        if isinstance(scan, LaserScan):
            c, s = math.cos(pose[2]), math.sin(pose[2])
            try:
                pts = scan_points(scan, self._sensor, max_range=3.0, min_points=1)
            except ScanMatchError:
                return np.zeros((0, 2))  # nothing within range
            return pts @ np.array([[c, -s], [s, c]]).T + pose[:2]
        pts = np.asarray(scan, dtype=float).reshape(-1, 2)
        return pts[np.all(np.isfinite(pts), axis=1)]

    def _project(self, xy: np.ndarray) -> int:
        lo = self._index
        hi = min(len(self._path), lo + 30)
        d = np.linalg.norm(self._path[lo:hi] - xy, axis=1)
        self._index = lo + int(np.argmin(d))
        return self._index

    def _remaining(self, xy: np.ndarray) -> float:
        """The way left: from ``xy`` to its projection on the path (on a segment next to
        the nearest waypoint) and along the path to its end, m. Measured from the nearest
        waypoint instead, the way left grew while the base drove away from the first
        waypoint of a long segment (a sparse path), and the DWA reported it stuck."""
        i = self._project(xy)
        p, cum = self._path, self._cum
        best = float(np.linalg.norm(p[i] - xy) + cum[-1] - cum[i])
        for j in (i - 1, i):  # the segments j -> j + 1 on either side of waypoint i
            if j < 0 or j + 1 >= len(p):
                continue
            seg = p[j + 1] - p[j]
            n2 = float(seg @ seg)
            if n2 < 1e-12:
                continue
            t = min(max(float((xy - p[j]) @ seg) / n2, 0.0), 1.0)
            along = cum[j] + t * (cum[j + 1] - cum[j])
            best = min(best, float(np.linalg.norm(p[j] + t * seg - xy) + cum[-1] - along))
        return best

    def _carrot(self, xy: np.ndarray, distance: float | np.ndarray | None = None
                ) -> np.ndarray:
        """The first path waypoint at least ``distance`` (default ``lookahead``; an array:
        one point per distance) m along the path beyond the robot's projection on it."""
        target = self._cum[self._index] + (self.config.lookahead if distance is None
                                           else distance)
        j = np.minimum(np.searchsorted(self._cum, target), len(self._path) - 1)
        return self._path[j]

    def _visible_carrot(self, pose: np.ndarray, tree: cKDTree | None
                        ) -> tuple[np.ndarray, float]:
        """The carrot (see :meth:`_carrot`) and how far along the path beyond the robot's
        projection it lies, m: the farthest waypoint up to ``lookahead`` ahead whose straight
        line from the robot keeps the body disc ``safety_margin`` clear of the scan (not
        nearer than the next waypoint); the ``lookahead`` carrot without a scan or when
        even the nearest line is not clear."""
        cfg = self.config
        carrot = self._carrot(pose[:2])
        if tree is None:
            return carrot, cfg.lookahead
        i = self._index
        cum = self._cum
        hi = min(int(np.searchsorted(cum, cum[i] + cfg.lookahead)), len(self._path) - 1)
        if hi <= i + 1:
            return carrot, cfg.lookahead
        radius = float(self.footprint[0, 2])
        for j in range(hi, i, -1):
            seg = self._path[j] - pose[:2]
            n = max(2, math.ceil(float(np.hypot(*seg)) / 0.05))
            pts = pose[:2] + seg * (np.arange(1, n + 1)[:, None] / n)
            d, _ = tree.query(pts, distance_upper_bound=radius + cfg.safety_margin)
            if np.all(d - radius >= cfg.safety_margin):
                return (carrot, cfg.lookahead) if j == hi else (self._path[j], cum[j] - cum[i])
        return carrot, cfg.lookahead

    def _finish(self, pose: np.ndarray, tree: cKDTree | None = None) -> DwaCommand:
        cfg = self.config
        v0, w0 = self._velocity
        if self._goal_yaw is not None:
            err = float(_wrap(self._goal_yaw - pose[2]))
            if abs(err) > cfg.yaw_tolerance and tree is not None:
                # The platform sweeps round as the base turns: turn the way that keeps the
                # footprint clear (the shorter way first), or say it cannot.
                if self._turn_sign == 0:
                    self._turn_sign = self._turn_way(pose, err, tree)
                    if self._turn_sign == 0:
                        self.cannot_turn_at_goal = True
                        return self._stuck("cannot turn to the goal heading: the footprint "
                                           "would come too close to an obstacle either way")
                if np.sign(err) != self._turn_sign and abs(err) > 0.5:
                    err += 2 * math.pi * self._turn_sign
            if abs(err) > cfg.yaw_tolerance or abs(w0) > 0.3:
                v = max(0.0, v0 - self.a_v * cfg.dt)
                w_des = float(np.clip(2.0 * err, -self.w_max, self.w_max))
                w = float(np.clip(w_des, w0 - self.a_w * cfg.dt, w0 + self.a_w * cfg.dt))
                self._velocity = np.array([v, w])
                return DwaCommand(v, w, DwaStatus.MOVING)
        if v0 > self.a_v * cfg.dt + 1e-9:
            # Arrived still moving: brake within the acceleration limit first (a box on
            # the platform must not slide), then report the goal reached.
            v = max(0.0, v0 - self.a_v * cfg.dt)
            w = float(np.clip(0.0, w0 - self.a_w * cfg.dt, w0 + self.a_w * cfg.dt))
            self._velocity = np.array([v, w])
            return DwaCommand(v, w, DwaStatus.MOVING)
        self._velocity = np.zeros(2)
        return DwaCommand(0.0, 0.0, DwaStatus.GOAL_REACHED)

    def _turn_way(self, pose: np.ndarray, err: float, tree: cKDTree) -> int:
        """+1 / -1: the direction of a clear in-place turn by ``err`` (rad; the shorter way
        first), 0 if both ways bring the footprint closer than the safety margin (or than
        it is now, when it is closer already)."""
        now = float(self._clearance(tree, pose[None, None, :])[0, 0])
        floor = min(self.config.safety_margin, now) - 1e-3
        first = 1 if err >= 0 else -1
        for sign in (first, -first):
            sweep = err if sign == first else err - 2 * math.pi * first
            n = max(2, math.ceil(abs(sweep) / 0.05))
            th = pose[2] + sweep * np.arange(1, n + 1) / n
            poses = np.column_stack([np.full(n, pose[0]), np.full(n, pose[1]), th])
            if self._clearance(tree, poses[None])[0].min() >= floor:
                return sign
        return 0

    def _stuck(self, message: str, clearance: float = math.inf) -> DwaCommand:
        self._velocity = np.zeros(2)
        return DwaCommand(0.0, 0.0, DwaStatus.STUCK, clearance, message)


def _rollout(pose: np.ndarray, v: np.ndarray, w: np.ndarray, horizon: float,
             steps: int) -> np.ndarray:
    """Poses along constant-(v, w) arcs: ``m x steps x 3`` at ``horizon / steps`` spacing."""
    t = (np.arange(1, steps + 1) * (horizon / steps))[None, :]
    v, w = v[:, None], w[:, None]
    th = pose[2] + w * t
    small = np.abs(w) < 1e-6
    safe_w = np.where(small, 1.0, w)
    x = np.where(small, pose[0] + v * t * math.cos(pose[2]),
                 pose[0] + v / safe_w * (np.sin(th) - math.sin(pose[2])))
    y = np.where(small, pose[1] + v * t * math.sin(pose[2]),
                 pose[1] - v / safe_w * (np.cos(th) - math.cos(pose[2])))
    return np.stack([x, y, th], axis=2)


def _wrap(a: np.ndarray | float) -> np.ndarray | float:
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi
