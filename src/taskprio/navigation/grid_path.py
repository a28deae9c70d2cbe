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
    cells, index, graph = costmap.region_graph(costmap.components == label,
                                               corner_cutting=False)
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
