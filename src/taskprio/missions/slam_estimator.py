"""State estimation by SLAM behind the dead-reckoning interface, and the map it keeps.

:class:`SlamEstimator` offers what :class:`~taskprio.navigation.DeadReckoning` offers to a
mission (``pose``, ``velocity``, ``update(wheels, time)``, ``time``), so a mission context
uses either without knowing which: it integrates the wheel odometry, reads a lidar scan
every ``scan_period`` seconds, feeds both to :class:`~taskprio.navigation.PoseGraphSlam`
and keeps an :class:`~taskprio.navigation.OccupancyGrid` of the keyframes (each new
keyframe is integrated; after a loop closure the grid is rebuilt from every keyframe at
its optimised pose). The pose it reports is the SLAM pose.

It also keeps the trajectories (SLAM, dead reckoning and, on a simulator, ground truth)
sampled at ``trajectory_period`` for the run's evaluation.

Lidar health: a scan is *usable* when it has at least :attr:`SlamEstimator.min_returns`
valid returns (finite, within ``[range_min, range_max]``; NaN, ``inf`` and empty scans are
not) and a time stamp later than the last usable scan's (a driver that hands out the same
scan again is stale). Unusable scans never reach SLAM, the map or the DWA's obstacles. When
no usable scan came for :attr:`~SlamEstimator.hold_s` the navigator holds the base still
(:attr:`~SlamEstimator.lidar_holding`); after :attr:`~SlamEstimator.fault_s`
:attr:`~SlamEstimator.lidar_fault` names the problem and mission I fails with it (a robot in
open space, with nothing within range, fails so too: there is nothing to map or to steer
by). SLAM health: once no scan matched the local map while the wheels drove
``lost_distance`` or turned ``lost_angle`` (:attr:`SlamEstimator.slam_fault`), the pose is
dead reckoning on wheels the scans disagree with, and mission I fails naming it.
"""

from __future__ import annotations

import math

import numpy as np

from taskprio.interface import LaserScan, RobotInterface
from taskprio.navigation import (
    DeadReckoning,
    OccupancyGrid,
    PoseGraphSlam,
    SlamConfig,
    StateEstimator,
)
from taskprio.navigation.scan_matching import relative, transform_points
from taskprio.robots.params import TurtlebotParams
from taskprio.validation import check_vector

__all__ = ["SlamEstimator", "scan_problem"]


class SlamEstimator(StateEstimator):
    """Wheel odometry + pose-graph SLAM + occupancy grid (see the module docstring); a
    :class:`~taskprio.navigation.estimator.StateEstimator` like dead reckoning.

    Args:
        robot: where scans come from.
        params: robot parameters (wheels, lidar mounting).
        initial_pose: the robot's pose in the map frame at the start.
        map_size: edge of the square the grid covers, centred on ``initial_pose``, m.
        scan_period: seconds between lidar scans fed to SLAM.
        trajectory_period: seconds between trajectory samples.
        hold_s: no usable scan for this long (s): the base holds still.
        fault_s: no usable scan for this long (s): :attr:`lidar_fault` names the problem.
    """

    #: Fewest valid returns of a usable scan (SLAM makes no keyframe of fewer).
    min_returns = 20

    def __init__(
        self,
        robot: RobotInterface,
        params: TurtlebotParams,
        initial_pose: tuple[float, float, float] | np.ndarray,
        map_size: float = 16.0,
        scan_period: float = 0.2,
        trajectory_period: float = 0.5,
        config: SlamConfig | None = None,
        hold_s: float = 1.0,
        fault_s: float = 3.0,
    ) -> None:
        self.robot = robot
        self.hold_s, self.fault_s = float(hold_s), float(fault_s)
        #: Robot time of the last usable scan (or of the first update), s.
        self.last_usable_scan: float | None = None
        self._last_stamp = -math.inf  # time stamp of the last usable scan
        #: What was wrong with the last unusable scan ("" after a usable one).
        self.scan_problem = ""
        #: Unusable scans read so far (the summary's ``lidar_unusable_scans``).
        self.unusable_scans = 0
        self.params = params
        self.odometry = DeadReckoning(params, initial_pose=initial_pose, method="exact")
        cfg = config or SlamConfig(sensor_pose=(params.lidar_x, 0.0, 0.0))
        self.slam = PoseGraphSlam(initial_pose, cfg)
        x0, y0 = float(initial_pose[0]), float(initial_pose[1])
        self.grid = OccupancyGrid((x0 - map_size / 2, y0 - map_size / 2), (map_size, map_size))
        self.scan_period = float(scan_period)
        self.trajectory_period = float(trajectory_period)
        #: The latest scan and the SLAM pose it was taken at.
        self.scan: LaserScan | None = None
        self.scan_pose: np.ndarray | None = None
        #: Goes up whenever the grid changes (new keyframe, rebuild after a loop closure).
        self.map_version = 0
        self._last_scan = -math.inf
        self._last_sample = -math.inf
        self._integrated = 0
        self._revision = 0
        self._grid_poses = np.zeros((0, 3))  # keyframe poses the grid was built with
        #: Areas cleared (:meth:`clear_area`): ``(keyframes before, centre in the frame
        #: of the newest of them, radius)``.
        self._clearings: list[tuple[int, np.ndarray, float]] = []
        #: Sampled trajectories ``[t, x, y, theta]``: SLAM, dead reckoning, ground truth.
        self.slam_path: list[np.ndarray] = []
        self.odometry_path: list[np.ndarray] = []
        self.true_path: list[np.ndarray] = []
        #: True poses ``[x, y, theta]`` whenever the base moved 5 mm or 0.02 rad (simulator
        #: only; for the wall clearance of the footprint).
        self.true_poses: list[np.ndarray] = []

    # ------------------------------------------------------------ StateEstimator
    @property
    def pose(self) -> np.ndarray:
        """SLAM pose ``[x, y, theta]`` in the map frame (the world frame in simulation)."""
        return self.slam.pose

    @property
    def velocity(self) -> np.ndarray:
        """``[v, w]`` from the wheel odometry, m/s and rad/s."""
        return self.odometry.velocity

    @property
    def time(self) -> float | None:
        """Time of the last accepted update, s."""
        return self.odometry.time

    @property
    def initialised(self) -> bool:
        """Whether a first reading has been stored."""
        return self.odometry.initialised

    def update(self, wheel_positions: object, time: float) -> np.ndarray:
        """Integrate the wheel readings; every ``scan_period`` also read and use a scan."""
        odom = self.odometry.update(wheel_positions, time)
        if self.last_usable_scan is None:
            self.last_usable_scan = float(time)
        scan = None
        if time - self._last_scan >= self.scan_period - 1e-9:
            self._last_scan = time
            scan = self._checked(self.robot.lidar_scan(), time)
        pose = self.slam.update(odom, scan)
        if scan is not None:
            self.scan, self.scan_pose = scan, pose
            self._update_map()
        if self.robot.is_simulated:
            true = np.asarray(self.robot.ground_truth_pose(), dtype=float)
            last = self.true_poses[-1] if self.true_poses else None
            if last is None or (math.hypot(*(true[:2] - last[:2])) > 0.005
                                or abs(true[2] - last[2]) > 0.02):
                self.true_poses.append(true)
        if time - self._last_sample >= self.trajectory_period - 1e-9:
            self._last_sample = time
            self.slam_path.append(np.array([time, *pose]))
            self.odometry_path.append(np.array([time, *odom]))
            if self.robot.is_simulated:
                self.true_path.append(np.array([time, *self.robot.ground_truth_pose()]))
        return pose

    # ------------------------------------------------------------ lidar health
    def _checked(self, scan: LaserScan, time: float, fresh: bool = True) -> LaserScan | None:
        """``scan`` if it is usable (see the module), else ``None`` (and why, in
        :attr:`scan_problem`). ``fresh=False``: the last scan again is usable too (the base
        stands still; a real lidar turns at 5-10 Hz)."""
        last = self._last_stamp if fresh else -math.inf
        problem = scan_problem(scan, last, self.min_returns)
        if problem:
            self.scan_problem = problem
            self.unusable_scans += 1
            return None
        self.scan_problem = ""
        self._last_stamp = max(self._last_stamp, float(scan.time))
        self.last_usable_scan = float(time)
        return scan

    @property
    def scan_age(self) -> float:
        """Seconds since the last usable scan (robot clock; 0 before the first update)."""
        now, last = self.odometry.time, self.last_usable_scan
        return 0.0 if now is None or last is None else float(now) - last

    @property
    def lidar_holding(self) -> bool:
        """Whether no usable scan came for :attr:`hold_s`: the base must not move."""
        return self.scan_age > self.hold_s

    @property
    def lidar_fault(self) -> str:
        """``""`` or, once no usable scan came for :attr:`fault_s`, the failure reason
        naming what was wrong with the last scan."""
        age = self.scan_age
        if age <= self.fault_s:
            return ""
        last = self.scan_problem or "never came"
        return f"lidar: no usable scan for {age:.1f} s (the last one {last}); base stopped"

    @property
    def slam_fault(self) -> str:
        """``""`` or, once SLAM is lost (no scan matched the map over a long stretch of
        wheel odometry: :attr:`~taskprio.navigation.PoseGraphSlam.lost`), why; mission I
        then fails with it."""
        return self.slam.lost

    # ------------------------------------------------------------ map
    def _update_map(self) -> None:
        slam = self.slam
        sensor = (self.params.lidar_x, 0.0, 0.0)
        if slam.map_revision != self._revision:
            self._revision = slam.map_revision
            poses = slam.keyframe_poses()
            old = self._grid_poses
            moved = poses[: len(old)] - old
            moved[:, 2] = (moved[:, 2] + math.pi) % (2 * math.pi) - math.pi
            if len(old) and (np.abs(moved[:, :2]).max() > 0.02 or np.abs(moved[:, 2]).max() > 0.01):
                # The loop closure moved the keyframes the grid was built from: rebuild.
                self.grid.rebuild(poses, [k.scan for k in slam.keyframes], sensor,
                                  clearings=self._clearings_at(poses))
                self._grid_poses = poses.copy()
                self._integrated = len(slam.keyframes)
                self.map_version += 1
                return
        if len(slam.keyframes) > self._integrated:
            poses = slam.keyframe_poses()
            for k in slam.keyframes[self._integrated:]:
                self.grid.integrate_scan(poses[k.index], k.scan, sensor)
            self._grid_poses = np.vstack([self._grid_poses, poses[self._integrated:]])
            self._integrated = len(slam.keyframes)
            self.map_version += 1

    def clear_area(self, xy: object, radius: float) -> None:
        """Clear the map within ``radius`` m of the map point ``xy`` (something the robot
        took away, an object it picked, was there): now, and in every rebuild after a loop
        closure, after the keyframes taken before now (their scans saw it). The disc is
        kept in the frame of the newest keyframe, so it moves with it when the pose graph
        is optimised."""
        centre = check_vector("cleared area centre", xy, 2, ("x", "y"))
        if not (math.isfinite(radius) and radius >= 0):
            raise ValueError(f"cleared area radius must be finite and >= 0, got {radius!r}")
        poses = self.slam.keyframe_poses()
        n = len(poses)
        # In the newest keyframe's frame (the map frame before the first).
        local = relative(poses[-1], (*centre, 0.0))[:2] if n else centre
        self._clearings.append((n, local, float(radius)))
        self.grid.clear_disc(centre, radius)
        self.map_version += 1

    def _clearings_at(self, poses: np.ndarray) -> list[tuple[int, np.ndarray, float]]:
        """The cleared areas in the map frame of the keyframe ``poses``."""
        return [(n, transform_points(poses[n - 1], local[None])[0] if n else local, radius)
                for n, local, radius in self._clearings]

    def relocalise(self) -> tuple[int, float]:
        """Re-localise now against the map of earlier visits
        (:meth:`~taskprio.navigation.PoseGraphSlam.relocalise`) with a fresh scan; the grid
        follows. Returns ``(accepted matches, how far the pose moved in m)``."""
        before = self.pose.copy()
        now = float(self.odometry.time or 0.0)
        scan = self._checked(self.robot.lidar_scan(), now, fresh=False)
        self._last_scan = now
        if scan is None:  # nothing to match: the pose stands
            return 0, 0.0
        accepted = self.slam.relocalise(self.odometry.pose, scan)
        self.scan, self.scan_pose = scan, self.pose
        self._update_map()
        return accepted, float(np.linalg.norm(self.pose[:2] - before[:2]))

    def scan_obstacles(self) -> np.ndarray:
        """Points of the latest scan in the map frame (n x 2), at the pose it was taken."""
        from taskprio.navigation.scan_matching import ScanMatchError, scan_points

        if self.scan is None or self.scan_pose is None:
            return np.zeros((0, 2))
        try:
            pts = scan_points(self.scan, (self.params.lidar_x, 0.0, 0.0), max_range=3.0)
        except ScanMatchError:
            return np.zeros((0, 2))
        return transform_points(self.scan_pose, pts)


def scan_problem(scan: object, last_stamp: float = -math.inf, min_returns: int = 20) -> str:
    """``""`` if ``scan`` is a usable :class:`LaserScan` (at least ``min_returns`` valid
    returns, a finite time stamp later than ``last_stamp``), else what is wrong with it
    (a phrase to follow "the last one": "had 0 valid returns of 360 (NaN: 360), 20
    needed", "is stale: ...", "was empty (no ranges)")."""
    if not isinstance(scan, LaserScan):
        return f"is not a LaserScan but {type(scan).__name__}"
    try:
        stamp = float(scan.time)
    except (TypeError, ValueError):
        stamp = math.nan
    if not math.isfinite(stamp):
        return f"has time stamp {scan.time!r}"
    if stamp <= last_stamp:
        return f"is stale: its time stamp {stamp:.3f} s did not move on"
    try:
        ranges = np.asarray(scan.ranges, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        return "has ranges that are not numbers"
    if not (math.isfinite(scan.angle_min) and math.isfinite(scan.angle_increment)):
        return "has non-finite angles"
    with np.errstate(invalid="ignore"):
        valid = int(np.count_nonzero(np.isfinite(ranges) & (ranges >= scan.range_min)
                                     & (ranges <= scan.range_max)))
    if valid >= min_returns:
        return ""
    if ranges.size == 0:
        return "was empty (no ranges)"
    n_nan = int(np.isnan(ranges).sum())
    n_inf = int(np.isinf(ranges).sum())
    other = ranges.size - valid - n_nan - n_inf
    parts = [f"{k}: {n}" for k, n in (("NaN", n_nan), ("no return", n_inf),
                                      ("out of range", other)) if n]
    hint = " - little within range (open space?)" if n_nan == 0 else ""
    return (f"had {valid} valid returns of {ranges.size} ({', '.join(parts)}), "
            f"{min_returns} needed{hint}")
