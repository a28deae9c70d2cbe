"""Next-best viewpoints for camera coverage: where to stand, and which way to turn, to see
the floor the camera has not seen yet.

:class:`CoverageSearch` works on a :class:`~taskprio.navigation.CameraCoverage`, the
occupancy grid and its cost map:

* **targets** (:func:`floor_targets`): known free cells at least ``target_clearance`` from
  an occupied cell, where an object could stand; and, with an ``object_size``, the
  **object cells** (:func:`object_cells`): occupied cells that may be an object the lidar
  mapped (a box on its own or against a wall), not a wall. An object cell is seen where a
  ray of an image ends on it (:attr:`CameraCoverage.surfaces`): seeing the floor round a
  mapped box is not seeing the box (its face may lie outside the image);
* **candidates**: traversable cells of the robot's region of the cost map on a lattice of
  ``spacing`` (room for the robot by construction; with a ``reach`` cost map of a narrower
  margin, its region from the robot: an island of the wider margin is not a trap), each
  with the target cells it sees turning all round (ray casting with the map's occupied and
  unknown cells blocking; only candidates within reach of an unseen target are cast);
* **viewable** targets: those seen already or seen by some candidate. Cells no reachable
  pose can see do not count, so the coverage :meth:`~CoverageSearch.fraction` can reach 1;
* :meth:`~CoverageSearch.next_viewpoint`: the candidate with the most unseen targets per
  second of the trip (cells of unseen patches, where an object could hide, count in full,
  thin slivers a quarter) (path length over ``speed`` plus the turn over ``turn_rate`` plus a
  fixed ``overhead``), preferring places where the base can turn all round; with the
  heading interval to sweep (the smallest arc holding every unseen target's bearing, less
  the field of view, plus ``sweep_margin`` at each end);
* the end: below ``threshold`` every unseen viewable cell is wanted; past it only unseen
  patches of at least ``min_patch`` cells (where an object could still hide: a fraction
  alone would let a pocket of a few per cent of the floor go unseen) and unseen object
  cells (each counts as a patch: it may be the object). The search is done
  (``None``) when no candidate sees ``min_gain`` wanted cells.

Every candidate is offered at most once (:meth:`~CoverageSearch.visited` or
:meth:`~CoverageSearch.reject`), so a search always ends.

Pure numpy/scipy. Frames: the grid's map frame, m and rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from taskprio.navigation.camera_coverage import CameraCoverage
from taskprio.navigation.costmap import CostMap
from taskprio.navigation.occupancy_grid import OccupancyGrid

__all__ = ["CoverageSearch", "Viewpoint", "floor_targets", "object_cells"]

#: Directions (rad) of the straight runs that :func:`object_cells` takes for walls.
_RUN_ANGLES = tuple(k * math.pi / 8 for k in range(8))


def _line(length: int, angle: float) -> np.ndarray:
    """A digital line of ``length`` cells at ``angle`` (rad) as a structuring element."""
    t = np.linspace(-0.5 * (length - 1), 0.5 * (length - 1), 4 * length)
    rows = np.floor(t * math.cos(angle) + 0.5).astype(int)
    cols = np.floor(t * math.sin(angle) + 0.5).astype(int)
    half = int(max(np.abs(rows).max(), np.abs(cols).max()))
    se = np.zeros((2 * half + 1, 2 * half + 1), dtype=bool)
    se[rows + half, cols + half] = True
    return se


def object_cells(grid: OccupancyGrid, object_size: float) -> np.ndarray:
    """Occupied cells that may be one of the objects looked for rather than a wall (a lidar
    that sees low objects maps them). With ``w`` = the object's width in cells plus two:

    * walls: straight runs of ``4 w`` cells in any of eight directions, gaps of up to
      ``2 w - 3`` cells along them closed first (grazing lidar rays leave gaps in a wall);
    * blocks: where a ``w`` x ``w`` square fits in the occupied cells, the holes of the
      outline that hold no free cell filled (a thick wall maps as its outline round
      unknown cells);
    * object cells: occupied cells more than a cell from every wall and block cell, in
      8-connected groups of two cells or more that fit in a ``w + 2`` square.

    So a box on its own, and the far side of a box standing against a wall or a block (it
    merges with it in the map). Boolean grid; empty for ``object_size <= 0``."""
    occ = grid.occupied()
    if not (math.isfinite(object_size) and object_size > 0) or not occ.any():
        return np.zeros(occ.shape, dtype=bool)
    width = math.ceil(object_size / grid.resolution) + 2
    runs = np.zeros(occ.shape, dtype=bool)
    for angle in _RUN_ANGLES:
        # Gaps closed first (| occ: scipy's closing erodes at the grid's edge).
        closed = occ | ndimage.binary_closing(occ, structure=_line(2 * width - 2, angle))
        runs |= ndimage.binary_opening(closed, structure=_line(4 * width, angle))
    # Blocks (a hole with free cells in it is a room, not the inside of a block).
    outline = runs | occ
    holes, _ = ndimage.label(ndimage.binary_fill_holes(outline) & ~outline)
    roomy = np.bincount(holes.ravel(), weights=grid.free().ravel()) > 0
    roomy[0] = True
    solid = outline | ~roomy[holes]
    wall = runs | ndimage.binary_opening(solid, structure=np.ones((width, width), dtype=bool))
    ring = np.ones((3, 3), dtype=bool)
    rest = occ & ~ndimage.binary_dilation(wall & occ, structure=ring)
    # What stands out must look like an object (a block's short face, broken off from
    # the rest of its outline, does not).
    labels, _ = ndimage.label(rest, structure=ring)
    out = np.zeros(occ.shape, dtype=bool)
    for i, box in enumerate(ndimage.find_objects(labels), start=1):
        if box is None or any(sl.stop - sl.start > width + 2 for sl in box):
            continue
        mine = labels[box] == i
        if np.count_nonzero(mine) >= 2:
            out[box] |= mine
    return out


def floor_targets(grid: OccupancyGrid, target_clearance: float) -> np.ndarray:
    """Known free cells whose centre is at least ``target_clearance`` m from every occupied
    cell centre: where an object of that half size could stand."""
    free = grid.free()
    occ = grid.occupied()
    if not occ.any():
        return free.copy()
    dist = ndimage.distance_transform_edt(~occ) * grid.resolution
    return free & (dist >= target_clearance)


@dataclass(frozen=True)
class Viewpoint:
    """A place to look from.

    Attributes:
        xy: base position, map frame, m.
        heading: heading to arrive with (the start of the sweep), rad.
        sweep: turn in place from ``heading`` (positive: theta increasing), rad.
        gain: unseen target cells expected to come into view (an object cell counting
            as ``min_patch``).
        turn_room: whether the base can turn all round there.
    """

    xy: np.ndarray
    heading: float
    sweep: float
    gain: int
    turn_room: bool


class CoverageSearch:
    """Chooses viewpoints until the viewable floor is covered (see the module docstring).

    Args:
        coverage: the camera coverage (updated by the caller as images are taken).
        spacing: lattice spacing of the candidate viewpoints, m.
        target_clearance: least distance of a target cell from an occupied cell, m.
        threshold: coverage fraction of the viewable targets at which the search ends.
        min_gain: a viewpoint must bring at least this many wanted cells into view.
        min_patch: past ``threshold``, only unseen patches of at least this many cells are
            wanted (smaller ones cannot hide an object: its sides would have been seen).
        speed, turn_rate, overhead: trip time model for ranking, m/s, rad/s, s.
        turn_radius: radius the footprint sweeps turning in place, m; with
            ``turn_margin`` (m) a candidate's clearance above it gives ``turn_room``.
        sweep_margin: extra turn at both ends of a sweep, rad (images are taken at
            intervals, not continuously).
        object_size: footprint of the objects looked for, m (for :func:`object_cells`;
            0: occupied cells are never targets).
    """

    def __init__(self, coverage: CameraCoverage, spacing: float = 0.2,
                 target_clearance: float = 0.05, threshold: float = 0.97,
                 min_gain: int = 4, min_patch: int = 9, speed: float = 0.2, turn_rate: float = 0.6,
                 overhead: float = 3.0, turn_radius: float = 0.0, turn_margin: float = 0.03,
                 sweep_margin: float = 0.3, object_size: float = 0.0) -> None:
        if not 0.0 < threshold <= 1.0:
            raise ValueError(f"threshold must be in (0, 1], got {threshold!r}")
        for name, value in (("spacing", spacing), ("speed", speed), ("turn_rate", turn_rate)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        self.coverage = coverage
        self.spacing = float(spacing)
        self.target_clearance = float(target_clearance)
        self.threshold = float(threshold)
        self.min_gain = max(1, int(min_gain))
        self.min_patch = max(1, int(min_patch))
        self.speed, self.turn_rate, self.overhead = float(speed), float(turn_rate), float(overhead)
        self.turn_radius, self.turn_margin = float(turn_radius), float(turn_margin)
        self.sweep_margin = float(sweep_margin)
        if not (math.isfinite(object_size) and object_size >= 0):
            raise ValueError(f"object_size must be finite and >= 0, got {object_size!r}")
        self.object_size = float(object_size)
        #: Candidates ranked with their exact turn in :meth:`next_viewpoint`.
        self.shortlist = 30
        #: Target cells (boolean grid) of the last :meth:`prepare`.
        self.targets = np.zeros(coverage.shape, dtype=bool)
        #: Object cells of the last :meth:`prepare` (targets too).
        self.objects = np.zeros(coverage.shape, dtype=bool)
        #: Targets some candidate (or an image taken) sees.
        self.viewable = np.zeros(coverage.shape, dtype=bool)
        self._candidates = np.zeros((0, 2))
        self._turn_room = np.zeros(0, dtype=bool)
        self._sees: list[np.ndarray] = []
        self._open = np.zeros(0, dtype=bool)
        self._rejected = np.zeros(0, dtype=bool)

    # ------------------------------------------------------------------ setup
    def prepare(self, grid: OccupancyGrid, costmap: CostMap, robot_xy: np.ndarray,
                known_objects: object = (), reach: CostMap | None = None) -> None:
        """Targets, candidates and what each candidate sees, for the current map (call
        again when the map has changed much, e.g. after more exploration).
        ``known_objects``: centres (m, map frame) of objects already identified, whose
        cells (within ``object_size`` of a centre) are no object cells to look at.
        ``reach``: the cost map (a narrower margin) whose region from the robot says where
        it can go; candidates are the traversable cells of ``costmap`` in it. Without it,
        the robot's region of ``costmap``. Pass the same map to :meth:`next_viewpoint`."""
        cov = self.coverage
        if grid.shape != cov.shape or costmap.shape != cov.shape or (
                reach is not None and reach.shape != cov.shape):
            raise ValueError(f"grid {grid.shape} / cost maps {costmap.shape} "
                             f"{None if reach is None else reach.shape} do not match the "
                             f"coverage grid {cov.shape}")
        blocking = grid.occupied() | grid.unknown()
        self.objects = object_cells(grid, self.object_size)
        known = np.asarray(list(known_objects), dtype=float).reshape(-1, 2)
        if self.objects.any() and len(known):
            cells = np.argwhere(self.objects)
            centres = grid.origin + (cells + 0.5) * grid.resolution
            d = np.linalg.norm(centres[:, None, :] - known[None, :, :], axis=2).min(axis=1)
            self.objects[tuple(cells[d <= self.object_size].T)] = False
        cov.surfaces = self.objects if self.objects.any() else None
        cov.recompute(blocking)
        self.targets = floor_targets(grid, self.target_clearance) | self.objects
        robot = np.asarray(robot_xy, dtype=float).reshape(2)
        if reach is None:
            region = costmap.region(robot, snap_radius=0.5)
        else:
            region = reach.region(robot, snap_radius=0.5) & costmap.traversable
        k = max(1, round(self.spacing / costmap.resolution))
        lattice = np.zeros(cov.shape, dtype=bool)
        lattice[k // 2::k, k // 2::k] = True
        cells = np.argwhere(region & lattice)
        unseen = self.targets & ~cov.seen
        reach = cov.view.max_range + math.hypot(*cov.view.offset)
        if unseen.any() and len(cells):
            near = ndimage.distance_transform_edt(~unseen) * cov.resolution
            cells = cells[near[cells[:, 0], cells[:, 1]] <= reach]
        else:
            cells = cells[:0]
        self._candidates = costmap.origin + (cells + 0.5) * costmap.resolution
        clearance = costmap.distance[cells[:, 0], cells[:, 1]] if len(cells) else np.zeros(0)
        self._turn_room = clearance >= self.turn_radius + self.turn_margin
        target_flat = self.targets.reshape(-1)
        self._sees = [seen[target_flat[seen]]
                      for seen in cov.all_round(cells, blocking, surfaces=cov.surfaces)]
        self._open = np.ones(len(self._candidates), dtype=bool)
        self._rejected = np.zeros(len(self._candidates), dtype=bool)
        self._update_viewable()

    def _update_viewable(self) -> None:
        viewable = self.targets & self.coverage.seen
        flat = viewable.reshape(-1)
        for i, s in enumerate(self._sees):
            if not self._rejected[i]:
                flat[s] = True
        self.viewable = viewable

    @property
    def _objects_flat(self) -> np.ndarray:
        return self.objects.reshape(-1)

    # ------------------------------------------------------------------ queries
    @property
    def candidates(self) -> np.ndarray:
        """Candidate viewpoints of the last :meth:`prepare` (n x 2, m)."""
        return self._candidates.copy()

    def fraction(self) -> float:
        """Fraction of the viewable targets seen (1.0 without viewable targets)."""
        return self.coverage.fraction(self.viewable) if self.viewable.any() else 1.0

    def unseen(self) -> np.ndarray:
        """Viewable target cells not seen yet (boolean grid)."""
        return self.viewable & ~self.coverage.seen

    def patches(self) -> np.ndarray:
        """Unseen viewable cells in 8-connected patches of at least ``min_patch`` cells,
        and unseen viewable object cells (boolean grid): where an object could still be
        hidden."""
        unseen = self.unseen()
        if self.min_patch <= 1 or not unseen.any():
            return unseen
        labels, _ = ndimage.label(unseen, structure=np.ones((3, 3), dtype=bool))
        sizes = np.bincount(labels.ravel())
        big = sizes >= self.min_patch
        big[0] = False
        return big[labels] | (unseen & self.objects)

    def _worth(self, cells: np.ndarray, i: int) -> int:
        """Cells of the flat mask ``cells`` that candidate ``i`` sees, an object cell
        counting as ``min_patch`` (a look at it may find the object)."""
        s = self._sees[i]
        hit = s[cells[s]]
        return int(len(hit) + (self.min_patch - 1) * np.count_nonzero(self._objects_flat[hit]))

    def wanted(self) -> np.ndarray:
        """The unseen cells a viewpoint should bring into view: every unseen viewable cell
        while the fraction is below ``threshold``, then those in :meth:`patches`."""
        return self.unseen() if self.fraction() < self.threshold else self.patches()

    def gains(self) -> np.ndarray:
        """Cells of :meth:`wanted` each open candidate would see (0 for closed ones)."""
        wanted = self.wanted().reshape(-1)
        out = np.zeros(len(self._candidates), dtype=np.int64)
        for i in range(len(self._sees)):
            if self._open[i]:
                out[i] = self._worth(wanted, i)
        return out

    def done(self) -> bool:
        """Whether the search is over: no open candidate would see ``min_gain`` cells of
        :meth:`wanted` (past ``threshold``: no unseen patch of ``min_patch`` cells that a
        reachable viewpoint could still look at)."""
        return not np.any(self.gains() >= self.min_gain)

    def next_viewpoint(self, costmap: CostMap, robot_xy: np.ndarray) -> Viewpoint | None:
        """The best next viewpoint from ``robot_xy`` over ``costmap`` (path lengths; the
        ``reach`` map of :meth:`prepare` where one was given), or ``None`` when
        :meth:`done`. The candidate stays open until :meth:`visited` or :meth:`reject`."""
        wanted = self.wanted().reshape(-1)
        gains = self.gains()
        ok = gains >= self.min_gain
        if not ok.any():
            return None
        # Ranked by what could hide an object first: cells of unseen patches count in
        # full, other wanted cells (thin slivers, below the threshold) a quarter.
        patches = self.patches().reshape(-1)
        value = np.array([self._worth(patches, i) if self._open[i] else 0
                          for i in range(len(self._sees))], dtype=float)
        value += 0.25 * (gains - value).clip(min=0)
        robot = np.asarray(robot_xy, dtype=float).reshape(2)
        start = robot
        if not costmap.is_traversable(start)[0]:
            near = costmap.nearest_traversable(start, 0.5)
            start = robot if near is None else near
        dist = costmap.path_distance(start)
        c = costmap.cells(self._candidates)
        inside = ((c[:, 0] >= 0) & (c[:, 0] < costmap.shape[0]) & (c[:, 1] >= 0)
                  & (c[:, 1] < costmap.shape[1]))
        d = np.full(len(c), np.inf)
        d[inside] = dist[c[inside, 0], c[inside, 1]]
        if not np.isfinite(d).any():
            # Unknown from here (e.g. the robot off the map's traversable region): straight
            # lines, the planner decides.
            d = np.linalg.norm(self._candidates - robot, axis=1)
        room = np.where(self._turn_room, 1.0, 0.5)
        usable = np.flatnonzero(ok & np.isfinite(d))
        # A first ranking without the turn (a full one at most), then the exact turn for
        # the best few.
        rough = value[usable] / (d[usable] / self.speed + self.overhead) * room[usable]
        best, best_score, best_sweep = -1, -math.inf, (0.0, 0.0)
        for i in usable[np.argsort(-rough)[:self.shortlist]]:
            heading, sweep = self._sweep(self._candidates[i], self._sees[i][wanted[self._sees[i]]])
            t = d[i] / self.speed + abs(sweep) / self.turn_rate + self.overhead
            score = value[i] / t * room[i]
            if score > best_score:
                best, best_score, best_sweep = int(i), score, (heading, sweep)
        if best < 0:
            return None
        return Viewpoint(self._candidates[best].copy(), best_sweep[0], best_sweep[1],
                         int(gains[best]), bool(self._turn_room[best]))

    def _sweep(self, xy: np.ndarray, flat: np.ndarray) -> tuple[float, float]:
        """Heading to start at and the turn (>= 0) that bring the cells ``flat`` into view
        from ``xy``."""
        cov = self.coverage
        rows, cols = np.divmod(flat, cov.shape[1])
        centres = cov.origin + (np.column_stack([rows, cols]) + 0.5) * cov.resolution
        b = np.sort(np.mod(np.arctan2(centres[:, 1] - xy[1], centres[:, 0] - xy[0]),
                           2 * math.pi))
        gaps = np.diff(np.concatenate([b, [b[0] + 2 * math.pi]]))
        k = int(np.argmax(gaps))
        lo = b[(k + 1) % len(b)]  # the arc starts after the largest empty gap
        width = 2 * math.pi - float(gaps[k])
        half = cov.view.half_fov * 0.8
        sweep = max(width - 2 * half, 0.0) + 2 * self.sweep_margin
        if sweep >= 2 * math.pi - 1e-9:
            return float(lo), 2 * math.pi
        start = lo + 0.5 * width - 0.5 * sweep
        return float(math.remainder(start - cov.view.heading, 2 * math.pi)), float(sweep)

    # ------------------------------------------------------------------ bookkeeping
    def _close(self, xy: np.ndarray, radius: float) -> np.ndarray:
        near = np.zeros(len(self._candidates), dtype=bool)
        if len(self._candidates):
            near = np.linalg.norm(self._candidates - np.asarray(xy).reshape(2), axis=1) < radius
            self._open &= ~near
        return near

    def visited(self, viewpoint: Viewpoint) -> None:
        """The robot looked from ``viewpoint``: never offer it again."""
        self._close(viewpoint.xy, 0.5 * self.spacing)

    def reject(self, viewpoint: Viewpoint, radius: float = 0.3) -> None:
        """``viewpoint`` could not be reached: close candidates within ``radius`` m of it.
        Targets only those saw stop counting as viewable."""
        self._rejected |= self._close(viewpoint.xy, max(radius, 0.5 * self.spacing))
        self._update_viewable()
