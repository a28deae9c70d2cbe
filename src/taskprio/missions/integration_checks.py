"""Checks of a mission I scenario as a whole, on the true geometry (walls, posts, boxes).

Called by :func:`~taskprio.missions.scenario_checks.check_scenario` (through
:func:`check_integration`) and by the layout generator; every problem raises
``fail(key, value, problem)``, which names the file, the key and the value.

What is checked, for each wanted id's place location (``targets.places``):

* it lies within the SLAM map (``targets.map_size``, a square centred on the start);
* a box of ``targets.object_size`` put there is inside no wall or post, and keeps
  :data:`PLACE_GAP_M` (centre to centre) from every other box of the world and from the
  other place locations (the cup and the box it carries must pass the neighbours);
* the base can get there from its start the way mission I does it: a spot reachable over
  the free floor (the base's centre :data:`BASE_CLEARANCE_M` from every wall, post and
  box), ``targets.place_distance`` to :data:`MAX_STANDOFF_M` from the place, with a
  straight line from it to within :data:`FINAL_REACH_M` of the place that the base's body
  clears. A place outside the area's walls has no such spot.

Marker ids: a box's ``marker_id`` must be unique among the boxes (the robot could not tell
two such boxes apart). A wanted id that no box carries is allowed: the robot is never told
where the objects are, so such a mission explores the whole area and then fails honestly
with "objects never found" (or, with ``require_all = false``, succeeds with the others).

The free floor is rasterised on a grid of :data:`CELL_M` cells (:func:`free_floor`); the
same grid tells the layout generator whether the free space is connected.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import ndimage

from taskprio.robots.params import TURTLEBOT

__all__ = [
    "BASE_CLEARANCE_M",
    "CELL_M",
    "FINAL_REACH_M",
    "MAX_STANDOFF_M",
    "PLACE_GAP_M",
    "FreeFloor",
    "check_integration",
    "free_floor",
    "parse_places",
    "reach_problem",
]

#: Grid cell of the free-floor raster, m.
CELL_M = 0.05
#: Smallest distance of the base's centre from a wall, post or box on the way, m: the body
#: radius plus the cost map's margin (the planner keeps 0.08 m; the last stretch less).
BASE_CLEARANCE_M = TURTLEBOT.body_radius + 0.05
#: Farthest stand-off from a place (or object) that mission I tries, m.
MAX_STANDOFF_M = 1.4
#: The whole-robot controller brings the cup over the place from this close, m.
FINAL_REACH_M = 0.35
#: Smallest distance between a place location and another place or a box, m.
PLACE_GAP_M = 0.3

Fail = Callable[[str, object, str], Exception]


# ----------------------------------------------------------------------------- parsing
def parse_places(parser: Any, ids: list[int], places: object) -> list[tuple[float, float]]:
    """``targets.places`` of mission I: a list of ``[x, y]`` in the order of
    ``targets.marker_ids``, or a table ``{id = [x, y]}`` (``[targets.places]`` with
    ``1 = [3.0, 1.0]``). Returns the places in the order of ``ids``."""
    if isinstance(places, dict):
        by_id: dict[int, tuple[str, object]] = {}
        for key, value in places.items():
            name = f"targets.places.{key}"
            try:
                k = int(key)
            except ValueError:
                k = None
            if k is None or str(key).strip() != str(key):
                raise parser.fail(name, value, f"key {key!r} is not a marker id")
            if k not in ids:
                raise parser.fail(name, value, f"marker id {k} is not wanted: targets.marker_ids "
                                  f"= {ids} (give a place only for a wanted id)")
            if k in by_id:
                raise parser.fail(name, value, f"marker id {k} has a place already (key "
                                  f"{by_id[k][0]!r})")
            by_id[k] = (key, value)
        missing = [i for i in ids if i not in by_id]
        if missing:
            raise parser.fail("targets.places", places, f"no place for wanted marker id(s) "
                              f"{missing}: every id of targets.marker_ids needs one")
        return [parser.as_vector(f"targets.places.{by_id[i][0]}", by_id[i][1], 2) for i in ids]
    if not isinstance(places, list) or len(places) != len(ids):
        n = len(places) if isinstance(places, list) else None
        got = "" if n is None else f" (got {n})"
        raise parser.fail("targets.places", places,
                          f"must be a list of {len(ids)} [x, y] places, one per marker id of "
                          f"targets.marker_ids = {ids}{got}, or a table {{id = [x, y]}}")
    return [parser.as_vector(f"targets.places[{i}]", p, 2) for i, p in enumerate(places)]


# ----------------------------------------------------------------------------- the floor
@dataclass(frozen=True)
class FreeFloor:
    """The floor rasterised: ``origin`` (x, y of cell (0, 0)'s corner, m), ``clearance``
    (distance of each cell centre from the nearest wall, post or box, m) and ``reachable``
    (cells the base's centre can get to from the start, keeping ``BASE_CLEARANCE_M``)."""

    origin: np.ndarray
    resolution: float
    clearance: np.ndarray
    reachable: np.ndarray

    #: Connected regions of the floor between walls and posts (0: occupied), any gap counts.
    rooms: np.ndarray | None = None

    def same_room(self, xy: Sequence[float]) -> bool:
        """Whether ``xy`` is on floor connected to the start's (through any gap)."""
        here = self.cell(xy)
        if here is None or self.rooms is None:
            return False
        reach = self.rooms[self.reachable]
        return bool(self.rooms[here]) and bool(len(reach)) and self.rooms[here] in reach

    def cell(self, xy: Sequence[float]) -> tuple[int, int] | None:
        i, j = (int(v) for v in np.floor((np.asarray(xy, float)[:2] - self.origin)
                                         / self.resolution))
        if 0 <= i < self.clearance.shape[0] and 0 <= j < self.clearance.shape[1]:
            return i, j
        return None

    def centres(self) -> np.ndarray:
        """Cell centres, shape ``(nx, ny, 2)``, m."""
        idx = np.indices(self.clearance.shape).transpose(1, 2, 0)
        return self.origin + (idx + 0.5) * self.resolution

    def clearance_at(self, pts: np.ndarray) -> np.ndarray:
        """Clearance at points (nearest cell; 0 outside the grid), m."""
        cells = np.floor((np.asarray(pts, float) - self.origin) / self.resolution).astype(int)
        inside = ((cells >= 0) & (cells < np.array(self.clearance.shape))).all(axis=1)
        out = np.zeros(len(cells))
        out[inside] = self.clearance[cells[inside, 0], cells[inside, 1]]
        return out


def _rect_mask(centres: np.ndarray, cx: float, cy: float, hx: float, hy: float,
               yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = centres[..., 0] - cx, centres[..., 1] - cy
    return (np.abs(c * dx + s * dy) <= hx) & (np.abs(-s * dx + c * dy) <= hy)


def free_floor(world: Any, extra: Sequence[Sequence[float]] = (),
               resolution: float = CELL_M, boxes: bool = True) -> FreeFloor:
    """Rasterise ``world``'s walls, posts and (``boxes``) boxes on the floor; the grid
    covers them, the start and the points ``extra`` with a 1 m margin."""
    pts = [world.start_pose[:2], *[p[:2] for p in extra]]
    for w in world.walls:
        pts += [w.start, w.end]
    pts += [o.centre for o in world.obstacles]
    pts += [b.position[:2] for b in world.boxes]
    arr = np.asarray(pts, dtype=float)
    lo, hi = arr.min(axis=0) - 1.0, arr.max(axis=0) + 1.0
    shape = tuple(int(v) for v in np.ceil((hi - lo) / resolution))
    origin = lo
    idx = np.indices(shape).transpose(1, 2, 0)
    centres = origin + (idx + 0.5) * resolution
    occupied = np.zeros(shape, dtype=bool)
    for w in world.walls:
        (x0, y0), (x1, y1) = w.start, w.end
        occupied |= _rect_mask(centres, (x0 + x1) / 2, (y0 + y1) / 2,
                               math.dist(w.start, w.end) / 2 + resolution / 2,
                               w.thickness / 2 + resolution / 2, math.atan2(y1 - y0, x1 - x0))
    for o in world.obstacles:
        occupied |= np.hypot(centres[..., 0] - o.centre[0],
                             centres[..., 1] - o.centre[1]) <= o.radius + resolution / 2
    fixed = occupied.copy()  # walls and posts: the boxes move
    if boxes:
        for b in world.boxes:
            occupied |= _rect_mask(centres, b.position[0], b.position[1],
                                   b.size[0] / 2 + resolution / 2,
                                   b.size[1] / 2 + resolution / 2, b.yaw)
    clearance = ndimage.distance_transform_edt(~occupied) * resolution
    free = clearance >= BASE_CLEARANCE_M
    labels, _ = ndimage.label(free)
    floor = FreeFloor(origin, resolution, clearance, np.zeros(shape, dtype=bool),
                      ndimage.label(~fixed)[0])
    start = floor.cell(world.start_pose[:2])
    if start is not None and labels[start]:
        object.__setattr__(floor, "reachable", labels == labels[start])
    else:  # the start itself is too close to something: grow from its neighbourhood
        if start is not None:
            d = np.hypot(*(centres - np.asarray(world.start_pose[:2])).transpose(2, 0, 1))
            near = (d <= 0.3) & free
            keep = np.unique(labels[near])
            object.__setattr__(floor, "reachable", np.isin(labels, keep[keep > 0]))
    return floor


def reach_problem(floor: FreeFloor, xy: Sequence[float], min_standoff: float) -> str | None:
    """Why the base cannot get to work at ``xy`` the way mission I approaches a target (see
    the module docstring), or ``None`` if it can."""
    target = np.asarray(xy, dtype=float)[:2]
    if not floor.same_room(target):
        return ("it is not in the part of the area the robot starts in (outside the area's "
                "walls, or in a part walled off from the start)")
    centres = floor.centres()
    dist = np.linalg.norm(centres - target, axis=-1)
    ring = floor.reachable & (dist >= min_standoff - 1e-9) & (dist <= MAX_STANDOFF_M)
    cands = centres[ring]
    if len(cands) == 0:
        reach = centres[floor.reachable]
        if len(reach) == 0:
            return "the base cannot move from its start (nothing around it is free)"
        nearest = float(np.min(np.linalg.norm(reach - target, axis=1)))
        return (f"the base cannot get within {MAX_STANDOFF_M:g} m of it from its start (the "
                f"nearest spot it reaches is {nearest:.2f} m away): outside the area, or "
                "walled in")
    # The straight line from each candidate to within FINAL_REACH_M of the target.
    order = np.argsort(np.linalg.norm(cands - target, axis=1))
    cands = cands[order][::max(1, len(cands) // 400)]
    u = np.linspace(0.0, 1.0, 24)
    d = np.linalg.norm(cands - target, axis=1)
    stop = np.clip((d - FINAL_REACH_M) / np.maximum(d, 1e-9), 0.0, 1.0)
    line = cands[:, None, :] + (target - cands)[:, None, :] * (u[None, :, None]
                                                                * stop[:, None, None])
    clear = floor.clearance_at(line.reshape(-1, 2)).reshape(len(cands), len(u))
    if (clear >= TURTLEBOT.body_radius + 0.02).all(axis=1).any():
        return None
    return (f"no spot for the base {min_standoff:g}-{MAX_STANDOFF_M:g} m from it has a clear "
            f"straight way to within {FINAL_REACH_M:g} m of it (too close to walls or "
            "furniture)")


# ----------------------------------------------------------------------------- the check
def check_integration(scenario: Any, fail: Fail) -> None:
    """Raise ``fail(key, value, problem)`` for the first problem of a mission I scenario
    (see the module docstring)."""
    from .scenario_checks import _box_rect, _rect_circle_overlap, _rect_rect_overlap, _wall_rect

    world, t = scenario.world, scenario.targets
    ids: list[int] = list(t["marker_ids"])
    places = [tuple(p) for p in t["places"]]
    size = tuple(t["object_size"])
    seen: dict[int, int] = {}
    for j, box in enumerate(world.boxes):
        if box.marker_id is None:
            continue
        if box.marker_id in seen:
            raise fail(f"boxes[{j}].marker_id", box.marker_id,
                       f"boxes[{seen[box.marker_id]}] carries that marker id already; in "
                       "mission I every box's marker id must be unique (the robot tells the "
                       "objects apart by it)")
        seen[box.marker_id] = j
    x0, y0 = world.start_pose[:2]
    half = t["map_size"] / 2
    floor = free_floor(world, extra=places)
    for i, (marker_id, place) in enumerate(zip(ids, places, strict=True)):
        key, value = f"targets.places[{i}]", [round(v, 6) for v in place]
        what = f"the place of marker {marker_id}"
        margin = 0.5 * math.hypot(size[0], size[1])
        if abs(place[0] - x0) > half - margin or abs(place[1] - y0) > half - margin:
            raise fail(key, value, f"{what} lies outside the SLAM map (targets.map_size = "
                       f"{t['map_size']:g} m, a square centred on robot.start_pose)")
        rect = (place[0], place[1], size[0] / 2, size[1] / 2, 0.0)
        for k, wall in enumerate(world.walls):
            if _rect_rect_overlap(rect, _wall_rect(wall)):
                raise fail(key, value, f"{what}: a box put there would be inside walls[{k}]")
        for k, post in enumerate(world.obstacles):
            if _rect_circle_overlap(rect, (post.centre[0], post.centre[1], post.radius)):
                raise fail(key, value, f"{what}: a box put there would be inside "
                           f"obstacles[{k}]")
        for k, box in enumerate(world.boxes):
            if box.marker_id == marker_id:
                continue  # its own box leaves from where it stands
            gap = math.dist(place, box.position[:2])
            if gap < PLACE_GAP_M or _rect_rect_overlap(rect, _box_rect(box)):
                raise fail(key, value, f"{what} is {gap:.2f} m from boxes[{k}] "
                           f"({box.name!r}); keep at least {PLACE_GAP_M:g} m")
        for k in range(i):
            gap = math.dist(place, places[k])
            if gap < PLACE_GAP_M:
                raise fail(key, value, f"{what} is {gap:.2f} m from targets.places[{k}]; "
                           f"place locations must be at least {PLACE_GAP_M:g} m apart")
        problem = reach_problem(floor, place, t["place_distance"])
        if problem:
            raise fail(key, value, f"{what} is out of the base's reach: {problem}")
