"""Mission I's own MCAP topics: SLAM map, pose and path, the planned path and the scans."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .context import MissionContext
from .navigator import Navigator
from .slam_estimator import SlamEstimator

__all__ = ["NavTopics"]


class NavTopics:
    """Mission I's own MCAP topics: the SLAM map (nav_msgs/OccupancyGrid, cropped to the
    known part, every ``map_period`` s), the SLAM pose and path, the latest plan
    (nav_msgs/Path) and the lidar scans SLAM used (sensor_msgs/LaserScan)."""

    def __init__(self, ctx: MissionContext, nav: Navigator, estimator: SlamEstimator,
                 map_period: float = 10.0, pose_period: float = 0.5) -> None:
        self.ctx, self.nav, self.estimator = ctx, nav, estimator
        self.map_period, self.pose_period = map_period, pose_period
        self._last_map = self._last_pose = -math.inf
        self._scan: object = None
        self._path: object = None

    def log(self, force: bool = False) -> None:
        from taskprio.logging import topics

        log = getattr(self.ctx, "run_logger", None)
        if log is None or log.closed:
            return
        t, est = self.ctx.time, self.estimator
        if est.scan is not None and est.scan is not self._scan:
            self._scan = sc = est.scan
            log.laser_scan(t, topics.LIDAR, sc.angle_min, sc.angle_increment, sc.ranges,
                           sc.range_min, sc.range_max)
        if self.nav.path is not self._path and len(self.nav.path):
            self._path = self.nav.path
            log.write(t, topics.PLANNED_PATH, "nav_msgs/Path", _path_msg(t, self.nav.path))
        if force or t - self._last_pose >= self.pose_period:
            self._last_pose = t
            pose = est.pose
            log.pose(t, topics.SLAM_POSE, (pose[0], pose[1], 0.0), pose[2])
        if force or t - self._last_map >= self.map_period:
            self._last_map = t
            if est.slam_path:
                xy = np.array(est.slam_path)[:, 1:4]
                log.write(t, topics.SLAM_PATH, "nav_msgs/Path", _path_msg(t, xy))
            log.write(t, topics.SLAM_MAP, "nav_msgs/OccupancyGrid", _grid_msg(t, est.grid))


def _stamp(t: float) -> dict[str, int]:
    ns = round(t * 1e9)
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _pose_msg(x: float, y: float, yaw: float = 0.0) -> dict[str, Any]:
    return {"position": {"x": float(x), "y": float(y), "z": 0.0},
            "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2),
                            "w": math.cos(yaw / 2)}}


def _path_msg(t: float, pts: np.ndarray) -> dict[str, Any]:
    """nav_msgs/Path of ``n x 2`` (or ``n x 3`` with yaw) points in the world frame."""
    from taskprio.logging import topics

    header = {"stamp": _stamp(t), "frame_id": topics.WORLD_FRAME}
    return {"header": header, "poses": [
        {"header": header, "pose": _pose_msg(p[0], p[1], p[2] if len(p) > 2 else 0.0)}
        for p in np.asarray(pts, dtype=float)]}


def _grid_msg(t: float, grid: Any) -> dict[str, Any]:
    """nav_msgs/OccupancyGrid of the known part of ``grid`` (0-100, -1 unknown). The grid's
    rows run along x, so the message (row-major in y) is its transpose."""
    from taskprio.logging import topics

    known = np.argwhere(~grid.unknown())
    lo, hi = (known.min(axis=0), known.max(axis=0) + 1) if len(known) else (
        np.zeros(2, int), np.ones(2, int))
    lo_odds = grid.log_odds[lo[0]:hi[0], lo[1]:hi[1]]
    prob = np.rint(100.0 / (1.0 + np.exp(-lo_odds))).astype(np.int8)
    prob[grid.unknown()[lo[0]:hi[0], lo[1]:hi[1]]] = -1
    origin = grid.origin + lo * grid.resolution
    return {"header": {"stamp": _stamp(t), "frame_id": topics.WORLD_FRAME},
            "info": {"map_load_time": _stamp(t), "resolution": float(grid.resolution),
                     "width": int(hi[0] - lo[0]), "height": int(hi[1] - lo[1]),
                     "origin": _pose_msg(origin[0], origin[1])},
            "data": prob.T.ravel().tolist()}
