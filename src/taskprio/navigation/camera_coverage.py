"""Which floor cells of a map the camera has actually seen (camera coverage).

The lidar map being complete does not mean the camera has looked everywhere: a low box in
a pocket behind furniture is under the lidar's plane and out of every image taken on the
way. :class:`CameraCoverage` keeps a boolean grid, aligned with an
:class:`~taskprio.navigation.OccupancyGrid`, of the floor cells that lay in the camera's
view when an image was taken: inside the horizontal field of view (with room for a target
of ``target_half_width`` to lie wholly in the image), between the camera's ``min_range``
and ``max_range``, and not hidden behind a *blocking* cell of the map (occupied, and by
default unknown too, since unknown space may hide a wall). Visibility is ray casting on
the grid (:func:`visible_cells`): rays every half a cell of arc at ``max_range``, samples
every half a cell along each ray, a ray ends at its first blocking cell.

:class:`CameraView` holds the camera's geometry, built from the robot's
:class:`~taskprio.interface.CameraInfo` (:meth:`CameraView.from_camera_info`), so the field
of view, the mounting and the near limit (where a target of a given height band still fits
in the image) come from the one place the camera is described.

Pure numpy. Frames: the grid's map frame (x, y in m), base poses ``(x, y, theta)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from taskprio.interface import CameraInfo
from taskprio.validation import check_vector

__all__ = ["CameraCoverage", "CameraView", "visible_cells"]


@dataclass(frozen=True)
class CameraView:
    """The camera's view of the floor plane.

    Attributes:
        offset: camera position in the base frame ``(x forward, y)``, m.
        heading: yaw of the optical axis in the base frame, rad.
        half_fov: half the horizontal field of view, rad.
        min_range, max_range: floor distances from the camera between which a target is
            seen (and recognised), m.
        target_half_width: half the width of a target that must lie wholly inside the
            image (a marker with its white margin), m: near the edges of the field of view
            a target is only seen once it fits.
    """

    offset: tuple[float, float]
    heading: float
    half_fov: float
    min_range: float
    max_range: float
    target_half_width: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 < self.half_fov <= math.pi:
            raise ValueError(f"half_fov must be in (0, pi] rad, got {self.half_fov!r}")
        if not (math.isfinite(self.max_range) and 0.0 <= self.min_range < self.max_range):
            raise ValueError("need 0 <= min_range < max_range (finite), got "
                             f"{self.min_range!r}, {self.max_range!r}")
        if not (math.isfinite(self.target_half_width) and self.target_half_width >= 0):
            raise ValueError(f"target_half_width must be >= 0, got {self.target_half_width!r}")

    @classmethod
    def from_camera_info(cls, camera: CameraInfo, max_range: float,
                         target_heights: tuple[float, float] = (0.0, 0.0),
                         target_half_width: float = 0.0) -> CameraView:
        """The view of a pinhole ``camera`` (intrinsics, ``base_T_camera`` in the NED-like
        base frame: x forward, y right, z down) for targets between ``target_heights``
        (low, high above the floor, m) and ``target_half_width`` wide, recognised up to
        ``max_range`` m. ``min_range`` is the nearest floor distance (along the optical
        axis' ground track) at which the whole height band lies inside the image rows."""
        if not (math.isfinite(max_range) and max_range > 0):
            raise ValueError(f"max_range must be finite and > 0, got {max_range!r}")
        T = np.asarray(camera.base_T_camera, dtype=float)
        K = np.asarray(camera.K, dtype=float)
        axis = T[:2, 2]
        if np.linalg.norm(axis) < 1e-6:
            raise ValueError("the camera looks straight up or down: no view of the floor ahead")
        heading = math.atan2(axis[1], axis[0])
        # Horizontal half field of view: the image edge column (pixel centres -0.5 .. w-0.5).
        half_fov = min(math.atan((camera.width / 2) / K[0, 0]), math.pi)
        lo, hi = sorted(float(h) for h in target_heights)
        inv = np.linalg.inv(T)
        u = np.array([math.cos(heading), math.sin(heading)])
        min_range = None
        for d in np.arange(0.01, max_range, 0.01):
            xy = T[:2, 3] + d * u
            pts = np.array([[xy[0], xy[1], -lo, 1.0], [xy[0], xy[1], -hi, 1.0]])
            p = pts @ inv.T
            if np.any(p[:, 2] <= 1e-6):
                continue
            v = K[1, 1] * p[:, 1] / p[:, 2] + K[1, 2]
            if np.all((v >= -0.5) & (v <= camera.height - 0.5)):
                min_range = float(d)
                break
        if min_range is None:
            raise ValueError(f"targets {lo:.3f}-{hi:.3f} m above the floor are never wholly in "
                             f"the image within {max_range} m")
        return cls((float(T[0, 3]), float(T[1, 3])), heading, half_fov, min_range,
                   float(max_range), float(target_half_width))

    def camera_pose(self, base_pose: object) -> np.ndarray:
        """``(x, y, heading)`` of the camera in the map for a base pose ``(x, y, theta)``."""
        x = check_vector("base pose", base_pose, 3, ("x", "y", "theta"))
        c, s = math.cos(x[2]), math.sin(x[2])
        ox, oy = self.offset
        return np.array([x[0] + c * ox - s * oy, x[1] + s * ox + c * oy, x[2] + self.heading])


def visible_cells(blocking: np.ndarray, origin: np.ndarray, resolution: float,
                  xy: np.ndarray, heading: float, half_fov: float, min_range: float,
                  max_range: float, target_half_width: float = 0.0,
                  surfaces: np.ndarray | None = None) -> np.ndarray:
    """Flat indices (row-major into ``blocking``) of the cells seen from map point ``xy``
    looking along ``heading`` (rad) with a half field of view ``half_fov`` (rad; ``pi``: all
    round), between ``min_range`` and ``max_range`` (m), by ray casting: a ray stops at its
    first ``blocking`` cell (or the grid's edge); the cell the viewer stands in does not
    block. A cell counts only where a target ``target_half_width`` wide centred there lies
    wholly inside the field of view.

    ``surfaces`` (boolean grid, optional): blocking cells whose face is what the camera
    looks at (an object the lidar mapped): such a cell counts as seen where a ray ends on
    it, with twice the target's half width to spare inside the field of view and one short
    of ``max_range`` (the face's centre may lie that far from the cell hit)."""
    shape = blocking.shape
    res = float(resolution)
    p = np.asarray(xy, dtype=float).reshape(2)
    step = 0.5 * res
    n_rays = max(8, math.ceil(2.0 * half_fov * max_range / step))
    full = half_fov >= math.pi - 1e-9
    if full:
        bearings = np.arange(n_rays) * (2.0 * math.pi / n_rays)
    else:
        bearings = np.linspace(-half_fov, half_fov, n_rays)
    r = np.arange(1, math.ceil(max_range / step) + 1) * step
    r = r[r <= max_range]
    angles = heading + bearings
    pts = p + r[None, :, None] * np.stack([np.cos(angles), np.sin(angles)], axis=1)[:, None, :]
    cells = np.floor((pts - np.asarray(origin, dtype=float)) / res).astype(np.int64)
    inside = ((cells[..., 0] >= 0) & (cells[..., 0] < shape[0]) & (cells[..., 1] >= 0)
              & (cells[..., 1] < shape[1]))
    flat = np.where(inside, cells[..., 0] * shape[1] + cells[..., 1], 0)
    own = math.floor((p[0] - origin[0]) / res) * shape[1] + math.floor((p[1] - origin[1]) / res)
    blocked = ~inside | (blocking.reshape(-1)[flat] & (flat != own))
    clear = ~np.logical_or.accumulate(blocked, axis=1)
    ok = clear & (r[None, :] >= min_range)
    hit = None
    if surfaces is not None:
        # The face's centre may lie a target's half width beyond the cell hit: the image
        # must hold both.
        hit = (_surface_hits(blocked, clear, inside, surfaces.reshape(-1)[flat])
               & (r[None, :] >= min_range) & (r[None, :] <= max_range - target_half_width))
    if not full and target_half_width > 0:
        b = np.abs(bearings)[:, None]
        ok &= (b + np.arctan2(target_half_width, r)[None, :]) <= half_fov
        if hit is not None:
            hit &= (b + np.arctan2(2.0 * target_half_width, r)[None, :]) <= half_fov
    if hit is not None:
        ok |= hit
    return np.unique(flat[ok])


def _surface_hits(blocked: np.ndarray, clear: np.ndarray, inside: np.ndarray,
                  surface: np.ndarray) -> np.ndarray:
    """Per ray (rows) and sample (columns): the first blocked sample of each ray, where it
    lies inside the grid on a ``surface`` cell."""
    first = blocked & np.concatenate([np.ones((len(blocked), 1), dtype=bool), clear[:, :-1]],
                                     axis=1)
    return first & inside & surface


class CameraCoverage:
    """The floor cells the camera has seen, on a grid aligned with an occupancy grid.

    Args:
        view: the camera's view (:class:`CameraView`).
        shape, origin, resolution: the occupancy grid's geometry (cells ``[row, col]``,
            rows along x; corner ``origin`` in m; cell edge in m).
    """

    def __init__(self, view: CameraView, shape: tuple[int, int], origin: object,
                 resolution: float) -> None:
        if not (math.isfinite(resolution) and resolution > 0):
            raise ValueError(f"resolution must be finite and > 0, got {resolution!r}")
        if len(shape) != 2 or min(shape) < 1:
            raise ValueError(f"shape must be two positive sizes, got {shape!r}")
        self.view = view
        self.shape = (int(shape[0]), int(shape[1]))
        self.origin = check_vector("coverage origin", origin, 2, ("x", "y"))
        self.resolution = float(resolution)
        #: Cells seen so far.
        self.seen = np.zeros(self.shape, dtype=bool)
        #: Base poses of the images observed, map frame (for :meth:`recompute`).
        self.poses: list[np.ndarray] = []
        #: Blocking cells that :meth:`observe` and :meth:`recompute` count as seen where a
        #: ray ends on them (boolean grid, or None): objects the lidar mapped, whose faces
        #: are what the camera looks at (:class:`~taskprio.navigation.CoverageSearch` sets
        #: its object cells here).
        self.surfaces: np.ndarray | None = None

    @classmethod
    def for_grid(cls, view: CameraView, grid: object) -> CameraCoverage:
        """Coverage aligned with an :class:`~taskprio.navigation.OccupancyGrid`."""
        return cls(view, grid.shape, grid.origin, grid.resolution)  # type: ignore[attr-defined]

    def view_from(self, base_pose: object, blocking: np.ndarray,
                  all_round: bool = False, surfaces: np.ndarray | None = None) -> np.ndarray:
        """Flat indices of the cells one image at ``base_pose`` sees (``all_round``: a
        full turn in place, seen from the base centre); ``surfaces``: blocking cells seen
        where a ray ends on them (:func:`visible_cells`)."""
        b = self._check_blocking(blocking)
        s = None if surfaces is None else self._check_blocking(surfaces)
        v = self.view
        if all_round:
            x = check_vector("base pose", base_pose, 3, ("x", "y", "theta"))
            reach = v.max_range + math.hypot(*v.offset)
            return visible_cells(b, self.origin, self.resolution, x[:2], 0.0, math.pi,
                                 v.min_range, reach, surfaces=s)
        cam = v.camera_pose(base_pose)
        return visible_cells(b, self.origin, self.resolution, cam[:2], cam[2], v.half_fov,
                             v.min_range, v.max_range, v.target_half_width, surfaces=s)

    def all_round(self, cells: np.ndarray, blocking: np.ndarray,
                  surfaces: np.ndarray | None = None) -> list[np.ndarray]:
        """For base positions at the centres of grid ``cells`` (n x 2 ``[row, col]``):
        the flat indices of the cells a full turn in place sees from each (as
        ``view_from(..., all_round=True)``, a ray every cell of arc at the far end). Fast for
        many positions: one table of integer ray offsets serves every cell centre."""
        b = self._check_blocking(blocking)
        s = None if surfaces is None else self._check_blocking(surfaces)
        v = self.view
        reach = v.max_range + math.hypot(*v.offset)
        res = self.resolution
        pad = math.ceil(reach / res) + 1
        h, w = self.shape
        wp = w + 2 * pad
        padded = np.ones((h + 2 * pad, wp), dtype=bool)
        padded[pad:pad + h, pad:pad + w] = b
        flat_blocking = padded.reshape(-1)
        flat_surface = None
        if s is not None:
            ps = np.zeros_like(padded)
            ps[pad:pad + h, pad:pad + w] = s
            flat_surface = ps.reshape(-1)
        step = 0.5 * res
        n_rays = max(8, math.ceil(2.0 * math.pi * reach / res))
        angles = np.arange(n_rays) * (2.0 * math.pi / n_rays)
        r = np.arange(1, math.ceil(reach / step) + 1) * step
        r = r[r <= reach]
        # From a cell centre, offsets in cells (the same for every cell centre).
        off = r[None, :, None] * np.stack([np.cos(angles), np.sin(angles)], axis=1)[:, None, :]
        d = np.floor(off / res + 0.5).astype(np.int64)
        table = d[..., 0] * wp + d[..., 1]
        near = r < v.min_range
        scratch = np.zeros_like(flat_blocking)
        out = []
        for row, col in np.asarray(cells, dtype=np.int64).reshape(-1, 2):
            base = (row + pad) * wp + (col + pad)
            idx = base + table
            blocked = flat_blocking[idx] & (idx != base)
            clear = ~np.logical_or.accumulate(blocked, axis=1)
            if flat_surface is not None:
                clear |= _surface_hits(blocked, clear, True, flat_surface[idx])
            clear[:, near] = False
            hit = idx[clear]
            scratch[hit] = True
            view = scratch.reshape(padded.shape)[pad:pad + h, pad:pad + w]
            out.append(np.flatnonzero(view))
            scratch[hit] = False
        return out

    def observe(self, base_pose: object, blocking: np.ndarray) -> int:
        """Mark what an image taken at ``base_pose`` (map frame) sees, with ``blocking``
        (boolean grid: cells the camera cannot see through) and :attr:`surfaces`. Returns
        how many cells are newly seen."""
        cells = self.view_from(base_pose, blocking, surfaces=self._surfaces())
        flat = self.seen.reshape(-1)
        new = int(np.count_nonzero(~flat[cells]))
        flat[cells] = True
        self.poses.append(np.asarray(base_pose, dtype=float).reshape(3).copy())
        return new

    def recompute(self, blocking: np.ndarray) -> None:
        """Rebuild :attr:`seen` from every observed pose against a newer map (and the
        current :attr:`surfaces`)."""
        self.seen[:] = False
        flat = self.seen.reshape(-1)
        surfaces = self._surfaces()
        for pose in self.poses:
            flat[self.view_from(pose, blocking, surfaces=surfaces)] = True

    def _surfaces(self) -> np.ndarray | None:
        s = self.surfaces
        if s is not None and np.asarray(s).shape != self.shape:
            raise ValueError(f"surfaces have shape {np.asarray(s).shape}, the coverage grid "
                             f"{self.shape}")
        return s

    def fraction(self, target: np.ndarray) -> float:
        """Fraction of the ``target`` cells (boolean grid) seen (1.0 for no target)."""
        t = self._check_blocking(target)
        total = int(np.count_nonzero(t))
        return 1.0 if total == 0 else float(np.count_nonzero(t & self.seen) / total)

    def _check_blocking(self, mask: np.ndarray) -> np.ndarray:
        m = np.asarray(mask, dtype=bool)
        if m.shape != self.shape:
            raise ValueError(f"mask has shape {m.shape}, the coverage grid {self.shape}")
        return m
