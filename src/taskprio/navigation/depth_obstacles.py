"""Low obstacles from an RGB-D camera's depth image.

The lidar's plane lies above the boxes, so a box that no marker identified yet is
invisible to it; the depth image sees it. :func:`depth_points` turns one depth image into
points in the map frame: obstacle points (pixels whose 3D point lies in a height band
above the floor, within a range) and floor points (pixels that see the floor, which clear
what an earlier image saw there, :class:`~taskprio.navigation.depth_memory.DepthMemory`).

Frames: the depth is along the optical axis of :class:`~taskprio.interface.CameraInfo`
(optical frame ``C``: x right, y down, z forward); ``camera.base_T_camera`` puts it in the
base frame ``R`` (x forward, y right, z down, origin on the floor), the base pose
``(x, y, theta)`` puts ``R`` in the map frame (NED). Pure numpy.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from taskprio.interface import CameraInfo
from taskprio.navigation.scan_matching import transform_points

__all__ = ["DepthObstacleConfig", "DepthPoints", "KeepOut", "depth_points"]


@dataclass(frozen=True)
class DepthObstacleConfig:
    """What counts as an obstacle in a depth image.

    Attributes:
        min_height, max_height: the band above the floor where a point is an obstacle, m
            (below: floor; above the lidar's plane the lidar sees it).
        floor_tolerance: a point within this of the floor is floor, m.
        max_range: points farther than this from the camera (horizontally) are left out, m.
        stride: every ``stride``-th pixel of every ``stride``-th row is used.
        footprint_margin: points within the body radius plus this of the base centre are
            the robot itself, m.
    """

    min_height: float = 0.03
    max_height: float = 0.30
    floor_tolerance: float = 0.015
    max_range: float = 2.0
    stride: int = 4
    footprint_margin: float = 0.04

    def __post_init__(self) -> None:
        for name in ("min_height", "max_height", "floor_tolerance", "max_range",
                     "footprint_margin"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        if not self.min_height < self.max_height:
            raise ValueError(f"min_height {self.min_height} must be below max_height "
                             f"{self.max_height}")
        if not (isinstance(self.stride, int) and self.stride >= 1):
            raise ValueError(f"stride must be an integer >= 1, got {self.stride!r}")


@dataclass(frozen=True)
class KeepOut:
    """A capsule in the map frame (the segment ``a``-``b`` widened by ``radius``, m) whose
    points are the robot's own (the arm, the cup, a held box): never obstacles."""

    a: np.ndarray
    b: np.ndarray
    radius: float

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Mask of the ``n x 2`` ``points`` inside the capsule."""
        a, b = np.asarray(self.a, float)[:2], np.asarray(self.b, float)[:2]
        d = b - a
        dd = float(d @ d)
        t = np.zeros(len(points)) if dd < 1e-12 else np.clip((points - a) @ d / dd, 0.0, 1.0)
        return np.hypot(*(points - a - t[:, None] * d).T) <= self.radius


@dataclass(frozen=True)
class DepthPoints:
    """One depth image's points in the map frame: ``obstacles`` (n x 2, in the height band)
    and ``floor`` (m x 2, on the floor), both within the range, the robot's own left out."""

    obstacles: np.ndarray
    floor: np.ndarray


def depth_points(depth: np.ndarray, camera: CameraInfo, base_pose: Sequence[float],
                 body_radius: float, config: DepthObstacleConfig | None = None,
                 keep_out: Sequence[KeepOut] = ()) -> DepthPoints:
    """The obstacle and floor points (map frame, m) that ``depth`` shows from ``base_pose``.

    Args:
        depth: ``camera.height x camera.width`` depth along the optical axis, m; ``NaN``,
            ``inf`` or values <= 0 are no return.
        camera: intrinsics and mounting (``base_T_camera``) of the depth image.
        base_pose: ``(x, y, theta)`` of the base in the map frame when it was taken.
        body_radius: the base's radius, m (its footprint is left out).
        config: the height band, range and subsampling (defaults if ``None``).
        keep_out: capsules in the map frame whose points are the robot's own.

    Raises:
        ValueError: ``depth`` not of the camera's size, or a non-finite pose.
    """
    cfg = config or DepthObstacleConfig()
    d = np.asarray(depth, dtype=float)
    if d.shape != (camera.height, camera.width):
        raise ValueError(f"depth image is {d.shape}, the camera's is "
                         f"{(camera.height, camera.width)}")
    pose = np.asarray(base_pose, dtype=float).reshape(-1)
    if pose.shape != (3,) or not np.isfinite(pose).all():
        raise ValueError(f"base_pose must be 3 finite numbers, got {base_pose!r}")
    s = cfg.stride
    vs, us = np.mgrid[0:camera.height:s, 0:camera.width:s]
    z = d[vs, us]
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(z) & (z > 0.0)
    z, us, vs = z[ok], us[ok], vs[ok]
    K = np.asarray(camera.K, dtype=float)
    x_c = (us - K[0, 2]) / K[0, 0] * z
    y_c = (vs - K[1, 2]) / K[1, 1] * z
    T = np.asarray(camera.base_T_camera, dtype=float)
    p = T[:3, :3] @ np.vstack([x_c, y_c, z]) + T[:3, 3:4]  # base frame, z down
    height = -p[2]
    cam_xy = T[:2, 3]
    near = np.hypot(p[0] - cam_xy[0], p[1] - cam_xy[1]) <= cfg.max_range
    body = np.hypot(p[0], p[1]) <= body_radius + cfg.footprint_margin
    keep = near & ~body
    xy = transform_points(pose, p[:2].T)
    for region in keep_out:
        keep &= ~region.contains(xy)
    obstacle = keep & (height >= cfg.min_height) & (height <= cfg.max_height)
    floor = keep & (np.abs(height) <= cfg.floor_tolerance)
    return DepthPoints(obstacles=xy[obstacle], floor=xy[floor])
