"""Frontier-based exploration: where known free space meets unknown space.

:func:`find_frontiers` labels frontier cells (free cells with an unknown 8-neighbour) into
8-connected clusters (:func:`scipy.ndimage.label`) and gives each cluster a *goal*: the
traversable cell within ``reach`` of the cluster that is reachable from the robot (same
traversable region of the cost map) and nearest to the cluster's centroid.

:class:`FrontierExplorer` picks the next goal (nearest reachable cluster, larger clusters
preferred), remembers goals that turned out unreachable (:meth:`FrontierExplorer.blacklist`)
and says when exploration is complete: no reachable, non-blacklisted cluster of at least
``min_cluster_size`` cells remains.

:func:`explored_fraction` measures how much of a reference free area (ground truth in
simulation) the grid knows as free.

Frames: the grid's map frame, m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from taskprio.navigation.costmap import CostMap
from taskprio.navigation.occupancy_grid import OccupancyGrid

__all__ = ["Frontier", "FrontierExplorer", "explored_fraction", "find_frontiers"]

_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class Frontier:
    """One frontier cluster.

    Attributes:
        centroid: map ``(x, y)`` of the cluster's cells' centre of mass, m.
        size: number of frontier cells.
        goal: map ``(x, y)`` the robot can drive to to see the cluster, or ``None`` when
            no reachable traversable cell lies within ``reach``.
        distance: straight-line distance from the robot to ``goal``, m (inf without goal).
    """

    centroid: np.ndarray
    size: int
    goal: np.ndarray | None
    distance: float


def frontier_mask(grid: OccupancyGrid, min_unknown_cells: int = 20) -> np.ndarray:
    """Free cells with an 8-neighbour in an unknown region of at least ``min_unknown_cells``
    cells (smaller unknown specks, e.g. between rays or behind a post, are not worth a
    trip)."""
    unknown = grid.unknown()
    if min_unknown_cells > 1:
        labels, n = ndimage.label(unknown, structure=_EIGHT)
        if n:
            sizes = np.bincount(labels.ravel())
            big = sizes >= min_unknown_cells
            big[0] = False
            unknown = big[labels]
    return grid.free() & ndimage.binary_dilation(unknown, structure=_EIGHT)


def find_frontiers(
    grid: OccupancyGrid,
    costmap: CostMap,
    robot_xy: np.ndarray,
    min_cluster_size: int = 5,
    reach: float = 0.6,
    min_unknown_cells: int = 20,
) -> list[Frontier]:
    """Frontier clusters of ``grid`` with goals reachable from ``robot_xy`` (see module).

    Args:
        grid: the occupancy grid.
        costmap: its cost map (defines where the robot may stand).
        robot_xy: the robot's map position, m.
        min_cluster_size: clusters with fewer cells are ignored (noise between rays).
        reach: largest distance from a goal to its cluster, m.
        min_unknown_cells: unknown regions smaller than this make no frontier.
    """
    robot = np.asarray(robot_xy, dtype=float).reshape(2)
    mask = frontier_mask(grid, min_unknown_cells)
    labels, n = ndimage.label(mask, structure=_EIGHT)
    if n == 0:
        return []
    index = np.arange(1, n + 1)
    sizes = ndimage.sum_labels(mask, labels, index).astype(int)
    centroids = np.array(ndimage.center_of_mass(mask, labels, index)).reshape(-1, 2)
    # Nearest frontier cell (hence cluster) and its distance for every cell.
    dist, (ri, ci) = ndimage.distance_transform_edt(labels == 0, return_indices=True)
    nearest_label = labels[ri, ci]
    dist = dist * grid.resolution
    # Robot not on a traversable cell (pressed against a wall): the nearest one's region.
    region = costmap.region(robot, snap_radius=0.5)
    occupied = grid.occupied()
    candidates = region & (dist <= reach)
    out = []
    for k in range(n):
        centroid = grid.origin + (centroids[k] + 0.5) * grid.resolution
        if sizes[k] < min_cluster_size:
            continue
        cells = np.argwhere(candidates & (nearest_label == k + 1))
        if len(cells):
            # The goal must see its frontier cell: no occupied cell on the segment.
            targets = np.column_stack([ri[cells[:, 0], cells[:, 1]], ci[cells[:, 0], cells[:, 1]]])
            cells = cells[_line_of_sight(occupied, cells, targets)]
        goal = None
        d_robot = math.inf
        if len(cells):
            centres = grid.origin + (cells + 0.5) * grid.resolution
            best = int(np.argmin(np.linalg.norm(centres - centroid, axis=1)))
            goal = centres[best]
            d_robot = float(np.linalg.norm(goal - robot))
        out.append(Frontier(centroid=centroid, size=int(sizes[k]), goal=goal, distance=d_robot))
    return out


def _line_of_sight(occupied: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """For cell pairs ``a[i]``, ``b[i]`` (n x 2), whether no occupied cell lies between."""
    n = int(np.abs(b - a).max(initial=0)) * 2 + 2
    t = np.linspace(0.0, 1.0, n)[None, :, None]
    pts = np.rint(a[:, None, :] + (b - a)[:, None, :] * t).astype(np.int64)
    return ~occupied[pts[..., 0], pts[..., 1]].any(axis=1)


class FrontierExplorer:
    """Chooses frontier goals, with a blacklist of goals found unreachable.

    Args:
        min_cluster_size: clusters with fewer cells are ignored.
        reach: largest goal-to-cluster distance, m.
        blacklist_radius: a frontier whose goal or centroid lies within this distance of a
            blacklisted goal is skipped, m.
        size_weight: metres of travel one frontier cell is worth when ranking goals.
    """

    def __init__(
        self,
        min_cluster_size: int = 5,
        reach: float = 0.6,
        blacklist_radius: float = 0.3,
        size_weight: float = 0.02,
    ) -> None:
        if min_cluster_size < 1:
            raise ValueError(f"min_cluster_size must be >= 1, got {min_cluster_size}")
        self.min_cluster_size = int(min_cluster_size)
        self.reach = float(reach)
        self.blacklist_radius = float(blacklist_radius)
        self.size_weight = float(size_weight)
        self._blacklist: list[np.ndarray] = []
        #: The frontiers found by the last :meth:`select_goal`.
        self.frontiers: list[Frontier] = []

    @property
    def blacklisted(self) -> list[np.ndarray]:
        """Goals marked unreachable, map ``(x, y)``."""
        return [b.copy() for b in self._blacklist]

    def blacklist(self, goal: np.ndarray) -> None:
        """Never choose a frontier near ``goal`` again (the planner or the drive failed)."""
        g = np.asarray(goal, dtype=float).reshape(2)
        if not np.all(np.isfinite(g)):
            raise ValueError(f"blacklisted goal must be finite, got {g.tolist()}")
        self._blacklist.append(g)

    def _is_blacklisted(self, f: Frontier) -> bool:
        for b in self._blacklist:
            if np.linalg.norm(f.centroid - b) < self.blacklist_radius:
                return True
            if f.goal is not None and np.linalg.norm(f.goal - b) < self.blacklist_radius:
                return True
        return False

    def candidates(
        self, grid: OccupancyGrid, costmap: CostMap, robot_xy: np.ndarray
    ) -> list[Frontier]:
        """Reachable, non-blacklisted frontiers, best first."""
        self.frontiers = find_frontiers(grid, costmap, robot_xy, self.min_cluster_size, self.reach)
        usable = [f for f in self.frontiers if f.goal is not None and not self._is_blacklisted(f)]
        return sorted(usable, key=lambda f: f.distance - self.size_weight * f.size)

    def select_goal(
        self, grid: OccupancyGrid, costmap: CostMap, robot_xy: np.ndarray
    ) -> Frontier | None:
        """The next frontier to drive to, or ``None`` when exploration is complete."""
        best = self.candidates(grid, costmap, robot_xy)
        return best[0] if best else None

    def complete(self, grid: OccupancyGrid, costmap: CostMap, robot_xy: np.ndarray) -> bool:
        """Whether no reachable, non-blacklisted frontier remains."""
        return self.select_goal(grid, costmap, robot_xy) is None


def explored_fraction(grid: OccupancyGrid, reference_free: np.ndarray) -> float:
    """Fraction of the cells of ``reference_free`` (a boolean mask over the grid, e.g. the
    true free floor) that the grid knows as free."""
    ref = np.asarray(reference_free, dtype=bool)
    if ref.shape != grid.shape:
        raise ValueError(f"reference mask has shape {ref.shape}, the grid {grid.shape}")
    total = int(ref.sum())
    if total == 0:
        raise ValueError("reference free area is empty")
    return float((grid.free() & ref).sum() / total)
