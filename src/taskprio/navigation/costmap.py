"""An inflated cost map for a round robot, from an occupancy grid.

The distance of every cell centre to the nearest occupied cell comes from one Euclidean
distance transform (:func:`scipy.ndimage.distance_transform_edt`). A cell is

* **lethal** when that distance is below ``footprint_radius`` (the robot centred there
  would overlap an obstacle),
* **traversable** when it is at least ``footprint_radius + safety_margin`` and the cell is
  known free (or unknown, with ``unknown_is_free``),
* and its **cost** decays from 1 at the safety distance to 0 at ``inflation_radius``, so a
  planner or an explorer can prefer the middle of a corridor.

Frames: the grid's map frame, metres.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from taskprio.navigation.occupancy_grid import OccupancyGrid
from taskprio.robots.params import TURTLEBOT

__all__ = ["CostMap"]


class CostMap:
    """Inflated cost map (see the module docstring).

    Args:
        grid: the occupancy grid (copied: later grid updates need a new cost map).
        footprint_radius: radius of the robot's footprint, m (Kobuki body by default).
        safety_margin: extra clearance required of traversable cells, m (mission I plans
            with 10 cm, so that the local controller's margins are met along the path).
        inflation_radius: distance at which the cost reaches 0, m.
        unknown_is_free: whether unknown cells may be traversed (optimistic planning; the
            local controller still avoids what the lidar sees). By default unknown cells
            are not traversable and the footprint keeps the safety distance from them as
            from obstacles, since unknown space may hide a wall.
    """

    def __init__(
        self,
        grid: OccupancyGrid,
        footprint_radius: float = TURTLEBOT.body_radius,
        safety_margin: float = 0.05,
        inflation_radius: float = 0.6,
        unknown_is_free: bool = False,
    ) -> None:
        for name, value in (("footprint_radius", footprint_radius),
                            ("safety_margin", safety_margin),
                            ("inflation_radius", inflation_radius)):
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
        self.origin = grid.origin.copy()
        self.resolution = grid.resolution
        self.shape = grid.shape
        self.footprint_radius = float(footprint_radius)
        self.safety_margin = float(safety_margin)
        self.inflation_radius = max(float(inflation_radius), footprint_radius + safety_margin)
        self.unknown_is_free = bool(unknown_is_free)
        self.occupied = grid.occupied().copy()
        self.free_cells = grid.free().copy()
        self.distance = _distance(self.occupied, self.resolution)
        safe = self.footprint_radius + self.safety_margin
        self.lethal = self.distance < self.footprint_radius
        if self.unknown_is_free:
            self.guarded_distance = self.distance
            self.traversable = (self.distance >= safe) & ~self.occupied
        else:
            # Unknown space may hide a wall: keep the footprint clear of it too.
            unknown = ~(self.occupied | self.free_cells)
            self.guarded_distance = _distance(self.occupied | unknown, self.resolution)
            self.traversable = (self.guarded_distance >= safe) & self.free_cells
        span = max(self.inflation_radius - safe, 1e-9)
        self.cost = np.clip((self.inflation_radius - self.distance) / span, 0.0, 1.0)
        self.cost[~self.traversable] = 1.0
        self._components: np.ndarray | None = None

    # ------------------------------------------------------------------ lookups
    def cells(self, points: np.ndarray) -> np.ndarray:
        """``[row, col]`` of map points (n x 2)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        return np.floor((pts - self.origin) / self.resolution).astype(np.int64)

    def _lookup(self, layer: np.ndarray, points: np.ndarray, outside: object) -> np.ndarray:
        c = self.cells(points)
        ok = (c[:, 0] >= 0) & (c[:, 0] < self.shape[0]) & (c[:, 1] >= 0) & (c[:, 1] < self.shape[1])
        out = np.full(len(c), outside, dtype=layer.dtype)
        out[ok] = layer[c[ok, 0], c[ok, 1]]
        return out

    def is_traversable(self, points: np.ndarray) -> np.ndarray:
        """Whether the robot centred at each map point (n x 2) is clear (outside: no)."""
        return self._lookup(self.traversable, points, False)

    def is_lethal(self, points: np.ndarray) -> np.ndarray:
        """Whether the robot centred at each point would overlap an obstacle (outside: no)."""
        return self._lookup(self.lethal, points, False)

    def clearance(self, points: np.ndarray) -> np.ndarray:
        """Distance of each point to the nearest occupied cell, m (outside: 0)."""
        return self._lookup(self.distance, points, 0.0)

    def guarded_clearance(self, points: np.ndarray) -> np.ndarray:
        """Distance of each point to the nearest occupied or unknown cell, m (unknown
        space may hide a wall; with ``unknown_is_free`` the same as :meth:`clearance`;
        outside: 0)."""
        return self._lookup(self.guarded_distance, points, 0.0)

    def cell_centre(self, cell: np.ndarray) -> np.ndarray:
        """Map coordinates of a cell centre."""
        return self.origin + (np.asarray(cell, dtype=float) + 0.5) * self.resolution

    # ------------------------------------------------------------------ reachability
    @property
    def components(self) -> np.ndarray:
        """Label of the 8-connected traversable region of every cell (0: not traversable)."""
        if self._components is None:
            self._components, _ = ndimage.label(self.traversable, structure=np.ones((3, 3)))
        return self._components

    def connected(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Whether map points ``a`` and ``b`` lie in the same traversable region."""
        la, lb = self._lookup(self.components, np.vstack([a, b]), 0)
        return bool(la != 0 and la == lb)

    def region(self, point: np.ndarray, snap_radius: float = 0.0) -> np.ndarray:
        """Cells of the traversable region of map point ``point`` (bool mask); a point
        not on a traversable cell (the robot pressed to a wall) takes the region of the
        nearest traversable cell within ``snap_radius`` m. Empty when there is none."""
        p = np.asarray(point, dtype=float).reshape(-1)[:2]
        if not self.is_traversable(p)[0] and snap_radius > 0.0:
            near = self.nearest_traversable(p, snap_radius)
            p = p if near is None else near
        label = self._lookup(self.components, p[None], 0)[0]
        return self.components == label if label else np.zeros(self.shape, dtype=bool)

    def path_distance(self, source: np.ndarray) -> np.ndarray:
        """Length of the shortest 8-connected path over traversable cells from the cell of
        map point ``source`` to every cell, m (``inf``: not reachable, or ``source`` not
        traversable). Unlike the straight-line distance it does not see through walls: a
        goal behind a wall is far unless the map leads round it."""
        from scipy.sparse.csgraph import dijkstra

        out = np.full(self.shape, np.inf)
        c = self.cells(source)[0]
        if not (0 <= c[0] < self.shape[0] and 0 <= c[1] < self.shape[1]
                and self.traversable[c[0], c[1]]):
            return out
        region = self.components == self.components[c[0], c[1]]
        _, index, graph = self.region_graph(region)
        out[region] = dijkstra(graph, directed=False, indices=int(index[c[0], c[1]]))
        return out

    def region_graph(self, region: np.ndarray, corner_cutting: bool = True
                     ) -> tuple[np.ndarray, np.ndarray, object]:
        """The 8-connected graph of the cells of ``region`` (boolean grid), edges weighted
        by their length in m: ``(cells n x 2, index grid (-1 outside), sparse n x n)``.
        Without ``corner_cutting`` a diagonal edge needs both cells beside it in the
        region too."""
        from scipy.sparse import coo_matrix

        h, w = self.shape
        index = np.full(self.shape, -1, dtype=np.int64)
        cells = np.argwhere(region)
        index[region] = np.arange(len(cells))
        rows, cols, weights = [], [], []
        for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
            r0, r1 = max(0, -dr), h - max(0, dr)
            c0, c1 = max(0, -dc), w - max(0, dc)
            a = index[r0:r1, c0:c1]
            b = index[r0 + dr:r1 + dr, c0 + dc:c1 + dc]
            ok = (a >= 0) & (b >= 0)
            if dr and dc and not corner_cutting:  # both cells beside the diagonal step
                ok &= region[r0 + dr:r1 + dr, c0:c1] & region[r0:r1, c0 + dc:c1 + dc]
            rows.append(a[ok])
            cols.append(b[ok])
            weights.append(np.full(int(ok.sum()), math.hypot(dr, dc) * self.resolution))
        n = len(cells)
        graph = coo_matrix((np.concatenate(weights), (np.concatenate(rows),
                                                      np.concatenate(cols))), shape=(n, n))
        return cells, index, graph.tocsr()

    def nearest_traversable(self, point: np.ndarray, radius: float) -> np.ndarray | None:
        """The traversable cell centre nearest to ``point`` within ``radius`` m, or ``None``."""
        c = self.cells(point)[0]
        k = math.ceil(radius / self.resolution)
        lo = np.maximum(c - k, 0)
        hi = np.minimum(c + k + 1, self.shape)
        if np.any(hi <= lo):
            return None
        window = self.traversable[lo[0]:hi[0], lo[1]:hi[1]]
        idx = np.argwhere(window)
        if len(idx) == 0:
            return None
        centres = self.origin + (idx + lo + 0.5) * self.resolution
        d = np.linalg.norm(centres - np.asarray(point, dtype=float).reshape(2), axis=1)
        best = int(np.argmin(d))
        return centres[best] if d[best] <= radius else None


def _distance(obstacles: np.ndarray, resolution: float) -> np.ndarray:
    """Distance of every cell centre to the nearest ``obstacles`` cell centre, m."""
    if not obstacles.any():
        return np.full(obstacles.shape, np.inf)
    return ndimage.distance_transform_edt(~obstacles) * resolution
