"""A log-odds occupancy grid built from planar scans.

Cells are square (``resolution`` m, 5 cm by default) and indexed ``[row, col]`` with rows
along the map's x axis and columns along y: cell ``(i, j)`` covers
``x in [x0 + i r, x0 + (i + 1) r)``, ``y in [y0 + j r, y0 + (j + 1) r)``. Each cell holds the
log-odds of being occupied; 0 is unknown (p = 0.5).

:meth:`OccupancyGrid.integrate_scan` casts every ray at once (numpy): cells a ray crosses
before its end point get ``log_odds_free`` (once per scan, however many rays cross them),
end cells get ``log_odds_occupied``; values are clamped. :meth:`OccupancyGrid.rebuild`
clears the grid and integrates keyframes again, which is what a caller does after SLAM
moved the keyframes (loop closure).

Frames: the map frame of SLAM (x, y in m); poses ``(x, y, theta)``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from taskprio.interface import LaserScan
from taskprio.navigation.scan_matching import compose
from taskprio.validation import check_vector

__all__ = ["OccupancyGrid"]


class OccupancyGrid:
    """Log-odds occupancy grid over a fixed rectangle of the map frame.

    Args:
        origin: map ``(x, y)`` of the grid's corner (the low x, low y corner), m.
        size: extent ``(x, y)`` covered, m.
        resolution: cell edge, m.
        log_odds_occupied, log_odds_free: increments for a hit / a pass-through.
        clamp: log-odds are kept in ``[-clamp, clamp]``.
        occupied_threshold, free_threshold: probabilities above / below which a cell counts
            as occupied / free (between: unknown).
        min_hits, reflect_ratio: a cell is occupied too when at least ``min_hits`` scans
            had a return in it and these are at least ``reflect_ratio`` of the scans whose
            rays reached it (:meth:`reflective`; ``min_hits = 0`` turns this off).
    """

    def __init__(
        self,
        origin: tuple[float, float] = (-10.0, -10.0),
        size: tuple[float, float] = (20.0, 20.0),
        resolution: float = 0.05,
        log_odds_occupied: float = 0.85,
        log_odds_free: float = -0.7,
        clamp: float = 5.0,
        occupied_threshold: float = 0.65,
        free_threshold: float = 0.35,
        min_hits: int = 3,
        reflect_ratio: float = 0.25,
    ) -> None:
        self.origin = check_vector("grid origin", origin, 2, ("x", "y"))
        ext = check_vector("grid size", size, 2, ("x", "y"))
        if not (math.isfinite(resolution) and resolution > 0):
            raise ValueError(f"grid resolution must be finite and > 0, got {resolution!r}")
        if np.any(ext < resolution):
            raise ValueError(f"grid size {ext.tolist()} must be at least one cell ({resolution})")
        if not (log_odds_occupied > 0 > log_odds_free and clamp > 0):
            raise ValueError(
                "need log_odds_occupied > 0 > log_odds_free and clamp > 0, got "
                f"{log_odds_occupied}, {log_odds_free}, {clamp}"
            )
        if not 0 < free_threshold <= 0.5 <= occupied_threshold < 1:
            raise ValueError(
                f"need 0 < free_threshold <= 0.5 <= occupied_threshold < 1, got "
                f"{free_threshold}, {occupied_threshold}"
            )
        if not (int(min_hits) >= 0 and 0.0 < float(reflect_ratio) <= 1.0):
            raise ValueError(f"need min_hits >= 0 and 0 < reflect_ratio <= 1, got {min_hits!r}, "
                             f"{reflect_ratio!r}")
        self.resolution = float(resolution)
        self.shape = (round(ext[0] / resolution), round(ext[1] / resolution))
        self.log_odds = np.zeros(self.shape)
        #: Per cell: scans with a return in it, and scans with a ray through it
        #: (see :meth:`reflective`).
        self.hits = np.zeros(self.shape, dtype=np.int32)
        self.passes = np.zeros(self.shape, dtype=np.int32)
        self.min_hits, self.reflect_ratio = int(min_hits), float(reflect_ratio)
        self.l_occ, self.l_free, self.clamp = float(log_odds_occupied), float(log_odds_free), clamp
        self._l_occ_thr = math.log(occupied_threshold / (1 - occupied_threshold))
        self._l_free_thr = math.log(free_threshold / (1 - free_threshold))
        #: Scans integrated since the last reset.
        self.scans_integrated = 0

    # ------------------------------------------------------------------ geometry
    def world_to_cell(self, points: np.ndarray) -> np.ndarray:
        """Integer ``[row, col]`` of map points (n x 2); may lie outside the grid."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        return np.floor((pts - self.origin) / self.resolution).astype(np.int64)

    def cell_to_world(self, cells: np.ndarray) -> np.ndarray:
        """Map coordinates of the centres of cells (n x 2 ``[row, col]``)."""
        c = np.asarray(cells, dtype=float).reshape(-1, 2)
        return self.origin + (c + 0.5) * self.resolution

    def in_bounds(self, cells: np.ndarray) -> np.ndarray:
        """Whether each ``[row, col]`` lies inside the grid."""
        c = np.asarray(cells).reshape(-1, 2)
        return (c[:, 0] >= 0) & (c[:, 0] < self.shape[0]) & (c[:, 1] >= 0) & (
            c[:, 1] < self.shape[1])

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the grid, m."""
        x0, y0 = self.origin
        return (x0, x0 + self.shape[0] * self.resolution, y0, y0 + self.shape[1] * self.resolution)

    # ------------------------------------------------------------------ state
    def probability(self) -> np.ndarray:
        """Occupancy probability of every cell."""
        return 1.0 / (1.0 + np.exp(-self.log_odds))

    def occupied(self) -> np.ndarray:
        """Boolean mask of cells believed occupied: by their log-odds, or
        :meth:`reflective`."""
        return (self.log_odds > self._l_occ_thr) | self.reflective()

    def free(self) -> np.ndarray:
        """Boolean mask of cells believed free (by their log-odds, and not
        :meth:`reflective`)."""
        return (self.log_odds < self._l_free_thr) & ~self.reflective()

    def unknown(self) -> np.ndarray:
        """Boolean mask of cells neither free nor occupied."""
        return ~(self.occupied() | self.free())

    def reflective(self) -> np.ndarray:
        """Cells that returned at least ``min_hits`` rays and at least ``reflect_ratio`` of
        the rays that reached them (ended in them or passed through).

        The count does not depend on the order of the scans, unlike the clamped log-odds:
        a thin wall seen along its length is crossed by many rays that run on to farther
        points of it, so a burst of those scans leaves its cells free in the log-odds
        although a large share of all rays that reached them ended there.
        """
        h = self.hits
        if self.min_hits == 0:
            return np.zeros(self.shape, dtype=bool)
        return (h >= self.min_hits) & (h >= self.reflect_ratio * (h + self.passes))

    def reset(self) -> None:
        """Forget everything (all cells unknown)."""
        self.log_odds[:] = 0.0
        self.hits[:] = 0
        self.passes[:] = 0
        self.scans_integrated = 0

    # ------------------------------------------------------------------ updates
    def integrate_scan(
        self,
        pose: object,
        scan: LaserScan,
        sensor_pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
        max_range: float = 8.0,
        miss_range: float | None = None,
    ) -> None:
        """Integrate one scan taken at the base ``pose`` (map frame).

        Args:
            pose: base pose ``(x, y, theta)`` in the map.
            scan: the scan; invalid readings are skipped (REP 117).
            sensor_pose: lidar pose in the base frame.
            max_range: hits farther than this only clear the cells up to ``max_range``.
            miss_range: rays without a return clear cells up to this distance (``None``:
                they are ignored, since "no return" may also be a bad reading).
        """
        base = check_vector("scan pose", pose, 3, ("x", "y", "theta"))
        sensor = check_vector("sensor pose", sensor_pose, 3, ("x", "y", "theta"))
        ranges = np.asarray(scan.ranges, dtype=float).reshape(-1)
        angles = scan.angle_min + scan.angle_increment * np.arange(ranges.size)
        with np.errstate(invalid="ignore"):
            hit = np.isfinite(ranges) & (ranges >= scan.range_min) & (ranges <= scan.range_max)
        ends = np.where(hit, np.minimum(ranges, max_range), np.nan)
        is_hit = hit & (ranges <= max_range)
        if miss_range is not None:
            miss = np.isinf(ranges) & (ranges > 0)
            ends = np.where(miss, miss_range, ends)
        use = np.isfinite(ends)
        if not use.any():
            return
        r, a, is_hit = ends[use], angles[use], is_hit[use]
        origin = compose(base, sensor)[:2]
        world_dirs = np.stack([np.cos(a), np.sin(a)], axis=1)
        c, s = math.cos(base[2] + sensor[2]), math.sin(base[2] + sensor[2])
        world_dirs = world_dirs @ np.array([[c, -s], [s, c]]).T
        self._cast(origin, world_dirs, r, is_hit)
        self.scans_integrated += 1

    def _cast(
        self, origin: np.ndarray, dirs: np.ndarray, r: np.ndarray, is_hit: np.ndarray
    ) -> None:
        res = self.resolution
        step = 0.5 * res
        n_steps = math.ceil(float(r.max()) / step) + 1
        t = np.arange(n_steps) * step  # samples along every ray
        # Free samples stop one half cell short of the end point.
        before = t[None, :] < (r[:, None] - 0.5 * res)
        pts = origin + t[None, :, None] * dirs[:, None, :]
        cells = np.floor((pts[before] - self.origin) / res).astype(np.int64)
        flat_free = self._flat(cells)
        end_pts = origin + r[:, None] * dirs
        flat_hit = self._flat(self.world_to_cell(end_pts[is_hit]))
        flat_free = np.setdiff1d(np.unique(flat_free), flat_hit, assume_unique=False)
        lo = self.log_odds.reshape(-1)
        lo[flat_free] += self.l_free
        self.passes.reshape(-1)[flat_free] += 1
        flat_hit = np.unique(flat_hit)
        lo[flat_hit] += self.l_occ
        self.hits.reshape(-1)[flat_hit] += 1
        np.clip(lo, -self.clamp, self.clamp, out=lo)

    def _flat(self, cells: np.ndarray) -> np.ndarray:
        ok = self.in_bounds(cells)
        c = cells[ok]
        return c[:, 0] * self.shape[1] + c[:, 1]

    def clear_disc(self, centre: object, radius: float) -> int:
        """Mark the cells whose centres lie within ``radius`` m of the map point ``centre``
        free, forgetting their returns: something the robot took away (an object it
        picked) is no longer there. The cells are as after one ray through them: later
        returns count as usual (something put there is mapped again after two scans).
        Returns the number of cells cleared.
        """
        c = check_vector("clearing centre", centre, 2, ("x", "y"))
        if not (math.isfinite(radius) and radius >= 0):
            raise ValueError(f"clearing radius must be finite and >= 0, got {radius!r}")
        r, k = self.disc_cells(c, radius)
        self.log_odds[r, k] = np.minimum(self.log_odds[r, k], self.l_free)
        self.hits[r, k] = 0
        self.passes[r, k] = 0
        return len(r)

    def disc_cells(self, centre: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """``(rows, cols)`` of the cells inside the grid whose centres lie within
        ``radius`` m of the map point ``centre`` (only the window round it is looked at)."""
        c, res = np.asarray(centre, dtype=float)[:2], self.resolution
        lo = np.maximum(np.floor((c - radius - self.origin) / res).astype(np.int64), 0)
        hi = np.minimum(np.floor((c + radius - self.origin) / res).astype(np.int64) + 1,
                        self.shape)
        if np.any(hi <= lo):
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        rows, cols = np.mgrid[lo[0]:hi[0], lo[1]:hi[1]]
        centres = self.origin + (np.stack([rows, cols], axis=-1) + 0.5) * res
        inside = np.linalg.norm(centres - c, axis=-1) <= radius
        return rows[inside], cols[inside]

    def rebuild(
        self,
        poses: Iterable[object],
        scans: Iterable[LaserScan],
        sensor_pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
        max_range: float = 8.0,
        miss_range: float | None = None,
        clearings: Iterable[tuple[int, object, float]] = (),
    ) -> None:
        """Clear the grid and integrate ``scans`` taken at ``poses`` (keyframes).

        ``clearings``: ``(index, centre, radius)`` discs (map frame, m) cleared
        (:meth:`clear_disc`) before the scan of that index is integrated (after all the
        earlier ones; past the last scan: at the end): what was taken away at that point
        of the run stays away in the rebuilt map although the earlier scans saw it.
        """
        self.reset()
        pending = sorted(((int(i), c, float(r)) for i, c, r in clearings),
                         key=lambda item: item[0])
        for n, (pose, scan) in enumerate(zip(poses, scans, strict=True)):
            while pending and pending[0][0] <= n:
                self.clear_disc(*pending.pop(0)[1:])
            self.integrate_scan(pose, scan, sensor_pose, max_range, miss_range)
        for _, centre, radius in pending:
            self.clear_disc(centre, radius)

    def occupied_points(self) -> np.ndarray:
        """Map coordinates of the centres of occupied cells (n x 2)."""
        return self.cell_to_world(np.argwhere(self.occupied()))

