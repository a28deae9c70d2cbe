"""The shortest path over a cost map's traversable cells, shortcut where the line is clear.

A sampling planner can miss a passage one or two cells wide within its budget although the
map connects both ends (:meth:`CostMap.connected`); a search over the cells themselves
cannot. :func:`grid_path` is that search: Dijkstra over the 8-connected traversable cells
(a diagonal step only where both cells beside it are traversable too, so the path never
cuts a blocked cell's corner), then shortcut greedily: from each kept waypoint, as far
along as a clear straight line reaches (checked every quarter cell, as
:func:`~.planner.path_blocked` checks). Deterministic; pure numpy and scipy.

Frames: the cost map's map frame, metres.
"""

from __future__ import annotations

import math

import numpy as np

from taskprio.navigation.costmap import CostMap

__all__ = ["grid_path", "segment_clear"]


def segment_clear(costmap: CostMap, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether every point of the segment ``a``-``b`` (map points, m), a quarter cell
    apart, lies in a traversable cell."""
    n = max(math.ceil(float(np.linalg.norm(b - a)) / (0.25 * costmap.resolution)), 1)
    pts = a + (b - a) * (np.arange(n + 1)[:, None] / n)
    return bool(costmap.is_traversable(pts).all())


def grid_path(costmap: CostMap, start: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
    """The shortest path over traversable cells from ``start`` to ``goal`` (map points,
    each in a traversable cell), shortcut: waypoints ``n x 2``, ``start`` first and
    ``goal`` last; ``None`` when no such path joins them.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    s, g = (np.asarray(p, dtype=float).reshape(2) for p in (start, goal))
    (si, sj), (gi, gj) = costmap.cells(np.vstack([s, g]))
    trav = costmap.traversable
    h, w = trav.shape
    if not (0 <= si < h and 0 <= sj < w and 0 <= gi < h and 0 <= gj < w
            and trav[si, sj] and trav[gi, gj]):
        return None
    label = costmap.components[si, sj]
    if costmap.components[gi, gj] != label:
        return None
    region = costmap.components == label
    index = np.full(trav.shape, -1, dtype=np.int64)
    cells = np.argwhere(region)
    index[region] = np.arange(len(cells))
    rows, cols, weights = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        r0, r1 = max(0, -dr), h - max(0, dr)
        c0, c1 = max(0, -dc), w - max(0, dc)
        a = index[r0:r1, c0:c1]
        b = index[r0 + dr:r1 + dr, c0 + dc:c1 + dc]
        ok = (a >= 0) & (b >= 0)
        if dr and dc:  # no corner cutting: both cells beside the diagonal step
            ok &= region[r0 + dr:r1 + dr, c0:c1] & region[r0:r1, c0 + dc:c1 + dc]
        rows.append(a[ok])
        cols.append(b[ok])
        weights.append(np.full(int(ok.sum()), math.hypot(dr, dc)))
    n = len(cells)
    graph = coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(n, n)).tocsr()
    src, dst = int(index[si, sj]), int(index[gi, gj])
    dist, pred = dijkstra(graph, directed=False, indices=src, return_predecessors=True)
    if not math.isfinite(dist[dst]):
        return None
    chain = [dst]
    while chain[-1] != src:
        chain.append(int(pred[chain[-1]]))
    centres = costmap.origin + (cells[chain[::-1]] + 0.5) * costmap.resolution
    way = np.vstack([s, centres[1:-1], g]) if len(centres) > 2 else np.vstack([s, g])
    # Shortcut: from each kept waypoint on, as far along as the straight line stays clear.
    out, i = [way[0]], 0
    while i < len(way) - 1:
        j = i + 1
        while j + 1 < len(way) and segment_clear(costmap, way[i], way[j + 1]):
            j += 1
        out.append(way[j])
        i = j
    return np.array(out)
