"""A small detour planner for the base among known objects (x-y plane, world NED, m).

The base moves as a differential drive does best among a few objects: turn in place, drive
straight, turn in place. :func:`plan_detour` finds the shortest such path from the base's
pose to a goal point over a visibility graph: the start, the goal, and waypoints on a ring
around every object where the whole footprint (platform included) can turn in place. Every
straight leg keeps the footprint ``margin`` from every object, every turn in place is checked
over the angle it sweeps (at the start) or over the full circle (at the waypoints).

This is the interim planner of the missions; a map-based planner (OMPL) and a local
controller (DWA) of the navigation stack can take its place where the world is not a handful
of known objects.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .footprint import Disc, Footprint

__all__ = ["DetourPlan", "plan_detour"]


@dataclass(frozen=True)
class DetourPlan:
    """A path found by :func:`plan_detour`.

    Attributes:
        waypoints: x-y points to drive to in turn, the goal last (world, m).
        length: path length, m.
        direct: whether the path is the straight line to the goal.
    """

    waypoints: tuple[tuple[float, float], ...]
    length: float
    direct: bool


def plan_detour(pose: Sequence[float], goal: Sequence[float], objects: Sequence[Disc],
                footprint: Footprint, margin: float = 0.03, ring_points: int = 16,
                ) -> DetourPlan | None:
    """The shortest turn-drive-turn path from ``pose = (x, y, theta)`` to ``goal = (x, y)``
    keeping ``margin`` from ``objects``, or ``None`` when there is none.

    The first turn (from ``theta`` to the first leg's heading) is checked over the angle it
    sweeps; turns at intermediate waypoints over the full circle. The turn at the goal (to
    whatever heading the caller wants) is the caller's to check.
    """
    objects = list(objects)
    start = np.asarray(pose, dtype=float)[:2]
    end = np.asarray(goal, dtype=float)[:2]
    nodes: list[np.ndarray] = [start, end]
    ring_r = footprint.turn_radius + margin + 0.02
    for ob in objects:
        for k in range(ring_points):
            a = 2 * math.pi * k / ring_points
            p = ob.centre + (ob.radius + ring_r) * np.array([math.cos(a), math.sin(a)])
            if footprint.turn_clear(p, objects, margin):
                nodes.append(p)
    theta0 = float(pose[2])

    def edge_ok(i: int, j: int) -> bool:
        a, b = nodes[i], nodes[j]
        if not footprint.drive_clear(a, b, objects, margin):
            return False
        if i == 0:  # the first turn, from the current heading
            d = b - a
            if float(np.hypot(*d)) < 1e-6:
                return True
            return footprint.turn_direction((a[0], a[1], theta0), math.atan2(d[1], d[0]),
                                            objects, margin) != 0
        return True

    # Dijkstra, edges checked lazily.
    n = len(nodes)
    dist = [math.inf] * n
    prev = [-1] * n
    dist[0] = 0.0
    heap = [(0.0, 0)]
    done = [False] * n
    while heap:
        d0, i = heapq.heappop(heap)
        if done[i]:
            continue
        done[i] = True
        if i == 1:
            break
        for j in range(1, n):
            if done[j] or j == i:
                continue
            w = float(np.hypot(*(nodes[j] - nodes[i])))
            if d0 + w >= dist[j] or not edge_ok(i, j):
                continue
            dist[j], prev[j] = d0 + w, i
            heapq.heappush(heap, (dist[j], j))
    if not math.isfinite(dist[1]):
        return None
    path = []
    k = 1
    while k != 0:
        path.append((float(nodes[k][0]), float(nodes[k][1])))
        k = prev[k]
    path.reverse()
    return DetourPlan(tuple(path), dist[1], direct=len(path) == 1)
