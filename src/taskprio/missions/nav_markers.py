"""Foxglove / RViz markers of mission I (``visualization_msgs/MarkerArray``, ROS 2).

Two topics (names in :mod:`taskprio.logging.topics`), both in the world frame (NED: z
down, the floor is z = 0), every ``period`` s of robot time and once more when the mission
ends:

* :data:`~taskprio.logging.topics.FRONTIER_MARKERS`: the frontier cells of the SLAM map
  (cyan points), one sphere per frontier cluster at its centroid (orange, with its size in
  cells as text), the blacklisted goals (grey) and the exploration goal being driven to
  (magenta); during the camera coverage search also the floor cells it still wants to see
  (yellow points) and the viewpoints looked from (green);
* :data:`~taskprio.logging.topics.DETECTION_MARKERS`: every detected marked object as a
  cube where the camera put it, wanted ones green (blue once placed, drawn at their place
  location), distractors red, each with a text ``id N (wanted | placed | ignored)``, and the
  place locations as flat cylinders labelled ``place N``.

Each array starts with a ``DELETEALL`` marker, so a viewer shows exactly the current set.
The builders (:func:`frontier_markers`, :func:`detection_markers`) are pure functions of
plain numbers; :class:`MarkerTopics` reads them off the running mission and
:func:`attach` hooks it into mission I's root.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

__all__ = [
    "ARROW", "CUBE", "CYLINDER", "DELETEALL", "POINTS", "SPHERE", "TEXT_VIEW_FACING",
    "MarkerTopics", "attach", "detection_markers", "frontier_markers", "marker",
]

# visualization_msgs/Marker constants.
ARROW, CUBE, SPHERE, CYLINDER, POINTS, TEXT_VIEW_FACING = 0, 1, 2, 3, 8, 9
ADD, DELETEALL = 0, 3

Colour = tuple[float, float, float, float]
FRONTIER_CELL: Colour = (0.0, 0.8, 0.9, 0.8)
CLUSTER: Colour = (1.0, 0.55, 0.0, 0.9)
BLACKLISTED: Colour = (0.5, 0.5, 0.5, 0.7)
GOAL: Colour = (0.9, 0.0, 0.9, 1.0)
WANTED: Colour = (0.1, 0.8, 0.1, 1.0)
PLACED: Colour = (0.1, 0.3, 1.0, 1.0)
DISTRACTOR: Colour = (0.9, 0.1, 0.1, 1.0)
PLACE: Colour = (0.1, 0.3, 1.0, 0.35)
TEXT: Colour = (1.0, 1.0, 1.0, 1.0)
UNSEEN: Colour = (1.0, 0.9, 0.0, 0.8)
VIEWPOINT: Colour = (0.2, 0.9, 0.3, 0.9)
#: At most this many frontier cells are drawn (evenly subsampled), to keep messages small.
MAX_FRONTIER_POINTS = 4000


def _stamp(t: float) -> dict[str, int]:
    ns = round(t * 1e9)
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _point(x: float, y: float, z: float = 0.0) -> dict[str, float]:
    return {"x": float(x), "y": float(y), "z": float(z)}


def marker(t: float, frame_id: str, ns: str, marker_id: int, kind: int,
           xyz: Sequence[float] = (0.0, 0.0, 0.0), scale: Sequence[float] = (0.1, 0.1, 0.1),
           colour: Colour = TEXT, yaw: float = 0.0, text: str = "",
           points: Iterable[Sequence[float]] = (), action: int = ADD) -> dict[str, Any]:
    """One ``visualization_msgs/Marker`` as a dict for :func:`taskprio.logging.cdr.encode`.

    Args:
        t: stamp, s of robot time.
        xyz: position in ``frame_id``, m; ``yaw`` about z, rad.
        scale: size along x, y, z, m (a text marker uses z as its height).
        colour: RGBA in 0..1.
        points: the points of a ``POINTS`` (or line) marker, m.
    """
    header = {"stamp": _stamp(t), "frame_id": frame_id}
    return {
        "header": header, "ns": ns, "id": int(marker_id), "type": int(kind),
        "action": int(action),
        "pose": {"position": _point(*xyz),
                 "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2),
                                 "w": math.cos(yaw / 2)}},
        "scale": dict(zip("xyz", (float(s) for s in scale), strict=True)),
        "color": dict(zip("rgba", (float(c) for c in colour), strict=True)),
        "lifetime": {"sec": 0, "nanosec": 0},  # for ever (until the next DELETEALL)
        "frame_locked": False,
        "points": [_point(*p) for p in points],
        "colors": [],
        "texture_resource": "",
        "texture": {"header": header, "format": "", "data": b""},
        "uv_coordinates": [],
        "text": text,
        "mesh_resource": "",
        "mesh_file": {"filename": "", "data": b""},
        "mesh_use_embedded_materials": False,
    }


def _delete_all(t: float, frame_id: str) -> dict[str, Any]:
    return marker(t, frame_id, "", 0, CUBE, action=DELETEALL)


def frontier_markers(t: float, frame_id: str, cells_xy: np.ndarray,
                     clusters: Sequence[tuple[Sequence[float], int]],
                     goal_xy: Sequence[float] | None = None,
                     blacklisted: Iterable[Sequence[float]] = (),
                     unseen_xy: np.ndarray | None = None,
                     viewpoints: Iterable[Sequence[float]] = ()) -> dict[str, Any]:
    """The frontier ``visualization_msgs/MarkerArray``.

    Args:
        cells_xy: ``n x 2`` centres of the frontier cells, m.
        clusters: ``(centroid xy, size in cells)`` of each frontier cluster.
        goal_xy: the exploration goal being driven to, or ``None``.
        blacklisted: goals given up as unreachable.
        unseen_xy: ``n x 2`` centres of the floor cells the camera coverage search still
            wants to see (yellow points), m.
        viewpoints: the coverage search's viewpoints looked from so far (green), m.
    """
    cells = np.asarray(cells_xy, dtype=float).reshape(-1, 2)
    if len(cells) > MAX_FRONTIER_POINTS:
        cells = cells[np.linspace(0, len(cells) - 1, MAX_FRONTIER_POINTS).astype(int)]
    out = [_delete_all(t, frame_id),
           marker(t, frame_id, "frontier_cells", 0, POINTS, scale=(0.04, 0.04, 0.04),
                  colour=FRONTIER_CELL, points=[(x, y, 0.0) for x, y in cells])]
    for k, (centroid, size) in enumerate(clusters):
        cx, cy = float(centroid[0]), float(centroid[1])
        out.append(marker(t, frame_id, "frontier_clusters", k, SPHERE, (cx, cy, -0.05),
                          (0.15, 0.15, 0.15), CLUSTER))
        out.append(marker(t, frame_id, "frontier_sizes", k, TEXT_VIEW_FACING, (cx, cy, -0.3),
                          (0.0, 0.0, 0.15), TEXT, text=f"{int(size)} cells"))
    for k, xy in enumerate(blacklisted):
        out.append(marker(t, frame_id, "frontier_blacklisted", k, SPHERE,
                          (float(xy[0]), float(xy[1]), -0.05), (0.12, 0.12, 0.12), BLACKLISTED))
    if unseen_xy is not None and len(unseen_xy):
        pts = np.asarray(unseen_xy, dtype=float).reshape(-1, 2)
        if len(pts) > MAX_FRONTIER_POINTS:
            pts = pts[np.linspace(0, len(pts) - 1, MAX_FRONTIER_POINTS).astype(int)]
        out.append(marker(t, frame_id, "camera_unseen", 0, POINTS, scale=(0.04, 0.04, 0.04),
                          colour=UNSEEN, points=[(x, y, 0.0) for x, y in pts]))
    for k, xy in enumerate(viewpoints):
        out.append(marker(t, frame_id, "camera_viewpoints", k, SPHERE,
                          (float(xy[0]), float(xy[1]), -0.05), (0.12, 0.12, 0.12), VIEWPOINT))
    if goal_xy is not None:
        gx, gy = float(goal_xy[0]), float(goal_xy[1])
        out.append(marker(t, frame_id, "exploration_goal", 0, SPHERE, (gx, gy, -0.1),
                          (0.25, 0.25, 0.25), GOAL))
        out.append(marker(t, frame_id, "exploration_goal", 1, TEXT_VIEW_FACING,
                          (gx, gy, -0.45), (0.0, 0.0, 0.18), GOAL, text="goal"))
    return {"markers": out}


def detection_markers(t: float, frame_id: str, object_size: Sequence[float],
                      found: Mapping[int, Sequence[float]],
                      placed: Mapping[int, Sequence[float]],
                      places: Mapping[int, Sequence[float]],
                      distractors: Mapping[int, Sequence[float]]) -> dict[str, Any]:
    """The detection ``visualization_msgs/MarkerArray``.

    Args:
        object_size: box size x, y, z, m.
        found: wanted id -> object top centre where the camera put it (x, y[, z]), m.
        placed: wanted id -> place location it was put at (x, y), m.
        places: wanted id -> its place location (x, y), m.
        distractors: other (ignored) id -> where it was seen (x, y), m.
    """
    sx, sy, sz = (float(v) for v in object_size)
    out = [_delete_all(t, frame_id)]
    centre_z = -sz / 2  # NED: a box on the floor
    label_z = -sz - 0.15

    def box(ns: str, k: int, xy: Sequence[float], colour: Colour, text: str) -> None:
        x, y = float(xy[0]), float(xy[1])
        out.append(marker(t, frame_id, ns, k, CUBE, (x, y, centre_z), (sx, sy, sz), colour))
        out.append(marker(t, frame_id, f"{ns}_text", k, TEXT_VIEW_FACING, (x, y, label_z),
                          (0.0, 0.0, 0.12), TEXT, text=text))

    for k, xy in sorted(places.items()):
        out.append(marker(t, frame_id, "places", k, CYLINDER, (xy[0], xy[1], -0.005),
                          (max(sx, sy) * 1.6, max(sx, sy) * 1.6, 0.01), PLACE))
        out.append(marker(t, frame_id, "places_text", k, TEXT_VIEW_FACING,
                          (xy[0], xy[1], -0.05), (0.0, 0.0, 0.1), PLACE[:3] + (1.0,),
                          text=f"place {k}"))
    for k, xy in sorted(found.items()):
        if k in placed:
            continue
        box("wanted", k, xy, WANTED, f"id {k} (wanted)")
    for k, xy in sorted(placed.items()):
        box("placed", k, xy, PLACED, f"id {k} (placed)")
    for k, xy in sorted(distractors.items()):
        box("distractors", k, xy, DISTRACTOR, f"id {k} (ignored)")
    return {"markers": out}


# ----------------------------------------------------------------------------- the mission
class MarkerTopics:
    """Writes both marker topics of a running mission I every ``period`` s of robot time.

    Reads, never changes: the exploration behaviour's explorer (its last frontiers and
    blacklist) and goal, the SLAM grid, the mission's object state and the navigator's
    known objects (distractors are kept there as ``"other <id>"``).
    """

    def __init__(self, ctx: Any, nav: Any, state: Any, explore: Any | None,
                 object_size: Sequence[float], period: float = 2.0) -> None:
        self.ctx, self.nav, self.state, self.explore = ctx, nav, state, explore
        self.object_size = tuple(float(v) for v in object_size)
        self.period = float(period)
        self._last = -math.inf
        self._detections: object = None
        self._frontier_state: object = None

    def log(self, force: bool = False) -> None:
        from taskprio.logging import topics

        log = getattr(self.ctx, "run_logger", None)
        if log is None or log.closed:
            return
        t = self.ctx.time
        if not force and t - self._last < self.period:
            return
        self._last = t
        frame = topics.WORLD_FRAME
        # Only when what they show may have changed (encoding the frontier cells is the
        # costly part; during a pick or a place nothing changes for a minute).
        key = self._frontier_key()
        if force or key != self._frontier_state:
            self._frontier_state = key
            log.write(t, topics.FRONTIER_MARKERS, "visualization_msgs/MarkerArray",
                      self._frontiers(t, frame))
        st = self.state
        distractors = {int(k.split()[1]): v for k, v in self.nav.objects.items()
                       if k.startswith("other ")}
        key = (sorted(st.found), sorted(st.placed), sorted(distractors))
        if force or key != self._detections:
            self._detections = key
            log.write(t, topics.DETECTION_MARKERS, "visualization_msgs/MarkerArray",
                      detection_markers(t, frame, self.object_size, st.found, st.placed,
                                        st.places, distractors))

    def _frontier_key(self) -> tuple:
        """What the frontier markers depend on: the map's version, the explorer's
        clusters and blacklist, the goal, the coverage search and what the camera saw."""
        ex = self.explore
        explorer = getattr(ex, "explorer", None)
        goal = getattr(ex, "goal", None)
        search = getattr(ex, "search", None)
        seen = getattr(getattr(search, "coverage", None), "seen", None)
        return (self.nav.estimator.map_version, id(explorer),
                tuple((tuple(np.round(f.centroid, 3)), f.size)
                      for f in getattr(explorer, "frontiers", [])),
                len(getattr(explorer, "blacklisted", [])),
                None if goal is None else tuple(np.round(goal, 3)), id(search),
                None if seen is None else int(np.count_nonzero(seen)),
                len(getattr(ex, "viewpoints_visited", [])))

    def _frontiers(self, t: float, frame: str) -> dict[str, Any]:
        from taskprio.navigation.frontiers import frontier_mask

        grid = self.nav.estimator.grid
        cells = np.argwhere(frontier_mask(grid))
        cells_xy = grid.origin + (cells + 0.5) * grid.resolution
        explorer = getattr(self.explore, "explorer", None)
        clusters = [(f.centroid, f.size) for f in getattr(explorer, "frontiers", [])]
        blacklisted = list(getattr(explorer, "blacklisted", []))
        goal = getattr(self.explore, "goal", None)
        search = getattr(self.explore, "search", None)
        unseen = None
        if search is not None:
            unseen = grid.origin + (np.argwhere(search.wanted()) + 0.5) * grid.resolution
        viewpoints = list(getattr(self.explore, "viewpoints_visited", []))
        return frontier_markers(t, frame, cells_xy, clusters, goal, blacklisted, unseen,
                                viewpoints)


def attach(root: Any, ctx: Any, nav: Any, state: Any) -> MarkerTopics:
    """Hook :class:`MarkerTopics` into mission I's root (whose ``topics.log(force)`` is
    called every tick and once at the end) and return it."""
    from .exploration import Explore

    explore = next((b for b in root.iterate() if isinstance(b, Explore)), None)
    markers = MarkerTopics(ctx, nav, state, explore, ctx.scenario.targets["object_size"])
    inner = root.topics.log

    def log(force: bool = False) -> None:
        inner(force)
        markers.log(force)

    root.topics.log = log
    return markers
