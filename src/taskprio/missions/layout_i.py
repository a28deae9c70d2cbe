"""Random indoor layouts for mission I (the integration task), for sweeps.

:func:`generate_layout_i` draws one layout from ``numpy.random.default_rng([seed, index])``
(world NED, metres, radians; the area's south-west corner at the origin):

* an area of ``W x H`` with ``W, H`` uniform in [5, 7] m and outer walls;
* one of two plans, each with a loop (so loop closure matters) and a dead end:

  - ``block``: a solid block in the middle (the loop runs round it) and a corridor
    0.9-1.2 m wide along one side wall, open at one end only (the dead end);
  - ``rooms``: a wall across the area with two doorways 0.9-1.1 m wide (the loop runs
    through both) and a stub wall in one room that closes off an alcove (the dead end);

* 1-2 pieces of furniture (solid blocks 0.3-0.5 m deep, 0.6-1.2 m long, against a wall or
  free-standing) and 0-2 posts (radius 0.08-0.12 m), each kept only if the free floor stays
  connected, no passage of the plan gets narrower than :data:`MIN_PASSAGE_M`, and a loop
  round an obstacle 0.8 m or more across remains;
* the start anywhere with :data:`START_CLEARANCE_M` of free floor around it, heading
  uniform;
* three wanted boxes (distinct random marker ids) out of sight of the start (every line
  from the start to the box crosses a wall or furniture), 1 m or more apart, each
  reachable by the base the way mission I approaches it; one distractor with another id
  anywhere reachable;
* three place locations reachable by the base (see
  :mod:`~taskprio.missions.integration_checks`), :data:`MIN_GAP_M` or more from the boxes,
  each other and the start;
* odometry error and noise like the shipped scenarios: wheel radius errors of 0.4-1.0 %
  (random signs), track error 1-3 %, encoder noise 0.001-0.003 rad, lidar noise 0-1 cm.

The time-outs scale with the layout: ``[mission] timeout_s`` is
:func:`mission_timeout_s` of the area and the number of wanted objects, and
``targets.wall_timeout_s`` is :data:`WALL_TIME_RATIO` times that. Everything else
(controller, object size, detection) comes from the shipped default scenario
``task_i.toml``. Every layout is loaded with
:func:`~taskprio.missions.load_scenario` before it is returned (so it passes
``check_scenario``); its free floor is flood-filled on a 5 cm grid to check that it is one
connected region.
"""

from __future__ import annotations

import math
import tempfile
import tomllib
from importlib import resources
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
from scipy import ndimage

from taskprio.sim.world import Box, CylinderObstacle, Wall

from .integration_checks import FreeFloor, free_floor, reach_problem

__all__ = ["MIN_GAP_M", "MIN_PASSAGE_M", "START_CLEARANCE_M", "WALL_TIME_RATIO",
           "free_space_connected", "generate_layout_i", "has_loop", "mission_timeout_s"]

#: Smallest distance between boxes, places and the start, m.
MIN_GAP_M = 0.6
#: Narrowest passage furniture may leave, m (the base is 0.354 m wide).
MIN_PASSAGE_M = 0.8
#: Free floor around the start, m.
START_CLEARANCE_M = 0.45
BOX = (0.10, 0.10, 0.12)
#: Simulated-time budget of a layout (``[mission] timeout_s``, see
#: :func:`mission_timeout_s`): a fixed part, s per m^2 of area, s per wanted object.
TIMEOUT_BASE_S, TIMEOUT_PER_M2_S, TIMEOUT_PER_OBJECT_S = 300.0, 35.0, 150.0
#: Wall-clock budget of one run (``targets.wall_timeout_s``) per simulated second of its
#: ``timeout_s``: a run that is slow on the wall clock (a busy machine) fails with a named
#: reason instead of holding up a sweep, yet MuJoCo (about 0.22 s of wall time per
#: simulated second on a 2-core machine) stays within it on a machine twice as slow.
WALL_TIME_RATIO = 0.6
#: Tries before a draw is given up and the next attempt starts.
_TRIES = 200


def mission_timeout_s(area_m2: float, n_objects: int) -> float:
    """The simulated-time budget of mission I on an area of ``area_m2`` (m^2) with
    ``n_objects`` wanted objects, s: ``TIMEOUT_BASE_S + TIMEOUT_PER_M2_S * area +
    TIMEOUT_PER_OBJECT_S * n_objects``, rounded up to 10 s (300 + 35 s/m^2 + 150 s per
    object: 2010 s for the default 6 m x 6 m area with three objects). Exploration time
    grows with the area, each fetch adds a pick, a drive and a place; the budget is about
    two to five times what healthy runs take, so a slow run that works (recoveries, long
    detours) is not cut off. A run that stops making progress ends long before it, on
    ``targets.stall_timeout_s``."""
    if not (math.isfinite(area_m2) and area_m2 > 0):
        raise ValueError(f"area_m2 must be a positive area, got {area_m2!r}")
    if isinstance(n_objects, bool) or not isinstance(n_objects, int) or n_objects < 0:
        raise ValueError(f"n_objects must be a count >= 0, got {n_objects!r}")
    t = TIMEOUT_BASE_S + TIMEOUT_PER_M2_S * area_m2 + TIMEOUT_PER_OBJECT_S * n_objects
    return float(10 * math.ceil(t / 10))


def _default_tables() -> dict[str, Any]:
    path = resources.files("taskprio.missions") / "scenarios" / "task_i.toml"
    return tomllib.loads(path.read_text())


def _world(start: tuple[float, float, float], walls: list[Wall],
           posts: list[CylinderObstacle], boxes: list[Box]) -> SimpleNamespace:
    return SimpleNamespace(start_pose=start, walls=walls, obstacles=posts, boxes=boxes)


def free_space_connected(floor: FreeFloor, width: float, height: float) -> bool:
    """Whether every cell of ``[0, width] x [0, height]`` where the base fits is reachable
    from the start (a flood fill of the base's free space)."""
    from .integration_checks import BASE_CLEARANCE_M

    centres = floor.centres()
    inside = ((centres[..., 0] > 0) & (centres[..., 0] < width) & (centres[..., 1] > 0)
              & (centres[..., 1] < height))
    fits = inside & (floor.clearance >= BASE_CLEARANCE_M)
    return bool(fits.any()) and bool((floor.reachable | ~fits).all())


def has_loop(floor: FreeFloor, min_island_m: float = 0.8) -> bool:
    """Whether the base's free space goes round an obstacle at least ``min_island_m``
    across (a wall between two doorways, a block; a lone post is too small to count)."""
    blocked = ~floor.reachable
    labels, _ = ndimage.label(blocked, structure=np.ones((3, 3), bool))
    border = set(np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0],
                                           labels[:, -1]]))) - {0}
    for k, region in enumerate(ndimage.find_objects(labels), start=1):
        if k in border or region is None:
            continue
        extent = max(sl.stop - sl.start for sl in region) * floor.resolution
        if extent >= min_island_m:
            return True
    return False


def _wide_regions(world: SimpleNamespace, width: float, height: float) -> int:
    """Number of regions of the area's floor that stay connected through passages at least
    MIN_PASSAGE_M wide."""
    floor = free_floor(world, boxes=False)
    centres = floor.centres()
    inside = ((centres[..., 0] > 0) & (centres[..., 0] < width) & (centres[..., 1] > 0)
              & (centres[..., 1] < height))
    return int(ndimage.label(inside & (floor.clearance >= MIN_PASSAGE_M / 2))[1])


def _plan_block(rng: np.random.Generator, w: float, h: float) -> tuple[list[Wall], str]:
    dw = rng.uniform(0.9, 1.2)  # dead-end corridor width
    side = rng.integers(4)  # which wall the corridor runs along (rotated below)
    ww, hh = (w, h) if side % 2 == 0 else (h, w)
    xl, xr = rng.uniform(1.1, 1.6), ww - rng.uniform(1.1, 1.6)
    yb, yt = rng.uniform(1.1, 1.5), hh - dw - rng.uniform(1.0, 1.3)
    opening = rng.uniform(1.0, 1.3)
    west = rng.random() < 0.5  # the corridor's open end
    corridor = (((opening, hh - dw), (ww, hh - dw)) if west else
                ((0.0, hh - dw), (ww - opening, hh - dw)))
    # The block is solid (one wall as thick as the block is deep): no closed-off space.
    block = _rotate((((xl, (yb + yt) / 2), (xr, (yb + yt) / 2))), side, w, h)
    block = Wall(block.start, block.end, thickness=float(yt - yb))
    return [block, _rotate(corridor, side, w, h)], "block"


def _plan_rooms(rng: np.random.Generator, w: float, h: float) -> tuple[list[Wall], str]:
    vertical = rng.random() < 0.5
    ww, hh = (w, h) if vertical else (h, w)
    xd = rng.uniform(0.45, 0.55) * ww
    d1 = rng.uniform(0.9, 1.1)
    d2 = rng.uniform(0.9, 1.1)
    y1 = rng.uniform(0.4, 1.0)  # lower doorway from y1 to y1 + d1
    y2 = hh - rng.uniform(0.4, 1.0) - d2  # upper doorway from y2 to y2 + d2
    segs = [((xd, 0.0), (xd, y1)), ((xd, y1 + d1), (xd, y2)), ((xd, y2 + d2), (xd, hh))]
    # The alcove: a stub wall from an outer wall in one room, 1.0-1.4 m from a corner.
    left = rng.random() < 0.5
    top = rng.random() < 0.5
    ya = hh - rng.uniform(1.0, 1.4) if top else rng.uniform(1.0, 1.4)
    room = xd if left else ww - xd
    length = rng.uniform(0.5, 0.65) * room
    segs.append(((0.0, ya), (length, ya)) if left else ((ww - length, ya), (ww, ya)))
    side = int(rng.choice([0, 2] if vertical else [1, 3]))
    walls = [_rotate(seg, side, w, h) for seg in segs]
    return walls, "rooms"


def _rotate(seg: tuple[tuple[float, float], tuple[float, float]], side: int, w: float,
            h: float) -> Wall:
    """Map a segment drawn in a frame turned by ``side`` quarter turns onto the area."""
    def f(p: tuple[float, float]) -> tuple[float, float]:
        x, y = p
        if side == 0:
            return x, y
        if side == 1:  # drawn in an h x w frame: swap axes
            return y, x
        if side == 2:  # upside down
            return w - x, h - y
        return w - y, h - x  # side 3: swapped and turned
    a, b = f(seg[0]), f(seg[1])
    return Wall(start=(float(a[0]), float(a[1])), end=(float(b[0]), float(b[1])))


def _visible(floor: FreeFloor, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether the straight line from ``a`` to ``b`` crosses no wall, post or furniture."""
    n = max(2, int(np.linalg.norm(b - a) / 0.025))
    pts = a + (b - a) * np.linspace(0.0, 1.0, n)[:, None]
    cells = np.floor((pts - floor.origin) / floor.resolution).astype(int)
    assert floor.rooms is not None
    return bool((floor.rooms[cells[:, 0], cells[:, 1]] > 0).all())


def _free_spot(rng: np.random.Generator, floor: FreeFloor, w: float, h: float,
               clearance: float, reachable: bool = True) -> np.ndarray | None:
    """A random point inside the area with ``clearance`` (and, with ``reachable``, one the
    base gets to from the start)."""
    centres = floor.centres()
    ok = floor.clearance >= clearance
    if reachable:
        ok &= floor.reachable
    ok &= (centres[..., 0] > 0) & (centres[..., 0] < w) & (centres[..., 1] > 0) & (
        centres[..., 1] < h)
    cells = np.argwhere(ok)
    if len(cells) == 0:
        return None
    c = cells[rng.integers(len(cells))]
    return floor.origin + (c + rng.uniform(0.2, 0.8, 2)) * floor.resolution


def _far(p: np.ndarray, others: list[np.ndarray], gap: float) -> bool:
    return all(float(np.linalg.norm(p - o)) >= gap for o in others)


def _draw(rng: np.random.Generator, defaults: dict[str, Any]) -> dict[str, Any] | None:
    w, h = rng.uniform(5.0, 7.0), rng.uniform(5.0, 7.0)
    outer = [Wall((0.0, 0.0), (w, 0.0)), Wall((w, 0.0), (w, h)), Wall((w, h), (0.0, h)),
             Wall((0.0, h), (0.0, 0.0))]
    inner, plan = (_plan_block if rng.random() < 0.5 else _plan_rooms)(rng, w, h)
    walls = outer + inner
    centre = (w / 2, h / 2, 0.0)
    # Furniture and posts, each kept only if the floor stays connected, wide and looped.
    posts: list[CylinderObstacle] = []
    furniture = 0
    regions = _wide_regions(_world(centre, walls, posts, []), w, h)
    for kind in ["furniture"] * int(rng.integers(1, 3)) + ["post"] * int(rng.integers(0, 3)):
        here = free_floor(_world(centre, walls, posts, []), boxes=False)
        for _ in range(30):
            x, y = rng.uniform(0.3, w - 0.3), rng.uniform(0.3, h - 0.3)
            if kind == "post":
                radius = float(rng.uniform(0.08, 0.12))
                if here.clearance_at(np.array([[x, y]]))[0] < radius + 0.3:
                    continue  # free-standing, not in or against a wall
                cand_walls, cand_posts = walls, [*posts, CylinderObstacle((x, y), radius)]
            else:
                length, depth = rng.uniform(0.6, 1.2), rng.uniform(0.3, 0.5)
                along_x = rng.random() < 0.5
                hx, hy = (length / 2, depth / 2) if along_x else (depth / 2, length / 2)
                if not (0.05 + hx <= x <= w - 0.05 - hx and 0.05 + hy <= y <= h - 0.05 - hy):
                    continue  # inside the area
                if here.clearance_at(np.array([[x, y]]))[0] < 0.05:
                    continue  # not inside a wall or another piece
                dx, dy = (hx, 0.0) if along_x else (0.0, hy)
                piece = Wall((x - dx, y - dy), (x + dx, y + dy), thickness=float(depth))
                cand_walls, cand_posts = [*walls, piece], posts
            probe = _world(centre, cand_walls, cand_posts, [])
            spot = _free_spot(rng, free_floor(probe, boxes=False), w, h, START_CLEARANCE_M,
                              reachable=False)
            if spot is None:
                continue
            probe.start_pose = (*spot, 0.0)
            floor = free_floor(probe, boxes=False)
            if (free_space_connected(floor, w, h) and has_loop(floor)
                    and _wide_regions(probe, w, h) <= regions):
                walls, posts = cand_walls, cand_posts
                furniture += kind == "furniture"
                break
    # The start.
    world = _world(centre, walls, posts, [])
    floor = free_floor(world, boxes=False)
    spot = _free_spot(rng, floor, w, h, START_CLEARANCE_M, reachable=False)
    if spot is None:
        return None
    start = (float(spot[0]), float(spot[1]), float(rng.uniform(-math.pi, math.pi)))
    world.start_pose = start
    floor = free_floor(world, boxes=False)
    if not (free_space_connected(floor, w, h) and has_loop(floor)):
        return None
    t = defaults["targets"]
    ids = [int(i) for i in rng.choice(50, size=4, replace=False)]
    wanted, other = ids[:3], ids[3]
    # Wanted boxes out of sight of the start, reachable for a pick.
    taken = [np.array(start[:2])]
    boxes: list[dict[str, Any]] = []
    xy0 = np.array(start[:2])
    for k in range(3):
        for _ in range(_TRIES):
            p = _free_spot(rng, floor, w, h, 0.3)
            if (p is None or not _far(p, taken, 1.0) or _visible(floor, xy0, p)
                    or reach_problem(floor, p, t.get("vicinity_distance", 0.6))):
                continue
            boxes.append({"name": f"box{k + 1}", "position": [float(p[0]), float(p[1])],
                          "size": list(BOX), "yaw": float(rng.uniform(-math.pi, math.pi)),
                          "marker_id": wanted[k], "marker_size": 0.075})
            taken.append(p)
            break
        else:
            return None
    for _ in range(_TRIES):
        p = _free_spot(rng, floor, w, h, 0.3)
        if p is not None and _far(p, taken, MIN_GAP_M):
            boxes.append({"name": "distractor", "position": [float(p[0]), float(p[1])],
                          "size": list(BOX), "yaw": float(rng.uniform(-math.pi, math.pi)),
                          "marker_id": other, "marker_size": 0.075})
            taken.append(p)
            break
    else:
        return None
    box_objs = [Box(b["name"], tuple(b["size"]), (*b["position"], -BOX[2] / 2), b["yaw"],
                    b["marker_id"]) for b in boxes]
    for b in box_objs:  # still reachable with the other boxes on the floor
        if b.name != "distractor":
            rest = [o for o in box_objs if o is not b]
            if reach_problem(free_floor(_world(start, walls, posts, rest)), b.position[:2],
                             t.get("vicinity_distance", 0.6)):
                return None
    floor = free_floor(_world(start, walls, posts, box_objs))
    places: list[list[float]] = []
    for _ in range(3):
        for _ in range(_TRIES):
            p = _free_spot(rng, floor, w, h, 0.3)
            if (p is None or not _far(p, taken, MIN_GAP_M)
                    or reach_problem(floor, p, t.get("place_distance", 0.5))):
                continue
            places.append([float(p[0]), float(p[1])])
            taken.append(p)
            break
        else:
            return None
    rnd = lambda lo, hi: float(rng.uniform(lo, hi))  # noqa: E731
    sign = rng.choice([-1.0, 1.0], size=3)
    world_t = dict(defaults.get("world", {}))
    world_t.update({
        "seed": int(rng.integers(0, 2**31 - 1)),
        "lidar_noise": rnd(0.0, 0.01),
        "wheel_radius_error": [float(sign[0]) * rnd(0.004, 0.01),
                               float(sign[1]) * rnd(0.004, 0.01)],
        "wheel_track_error": float(sign[2]) * rnd(0.01, 0.03),
        "encoder_noise": rnd(0.001, 0.003),
        "kinematic_camera": True,
    })
    targets = {k: v for k, v in t.items() if k not in ("marker_ids", "places")}
    timeout = mission_timeout_s(w * h, len(wanted))
    targets = {"marker_ids": wanted, "places": places, **targets,
               "wall_timeout_s": round(WALL_TIME_RATIO * timeout, 1)}
    return {
        "mission": {**defaults.get("mission", {}), "name": "I", "timeout_s": timeout},
        "robot": {**defaults.get("robot", {}), "start_pose": list(start)},
        "controller": dict(defaults.get("controller", {})),
        "world": world_t,
        "targets": targets,
        "walls": [{"start": list(wl.start), "end": list(wl.end),
                   **({"thickness": wl.thickness} if wl.thickness != 0.05 else {})}
                  for wl in walls],
        "obstacles": [{"centre": list(p.centre), "radius": p.radius} for p in posts],
        "boxes": boxes,
        "layout": {"plan": plan, "width": round(w, 3), "height": round(h, 3),
                   "furniture": furniture, "posts": len(posts)},
    }


def generate_layout_i(seed: int, index: int) -> dict[str, Any]:
    """One random mission I layout as a scenario table (see the module docstring);
    deterministic in ``(seed, index)``. The ``layout`` entry (plan, size, furniture) is
    for reports, not part of the scenario file."""
    from .scenario import ScenarioError, load_scenario
    from .sweep import layout_toml

    defaults = _default_tables()
    rng = np.random.default_rng([seed, index])
    for attempt in range(50):
        data = _draw(rng, defaults)
        if data is None:
            continue
        data["mission"]["description"] = (f"sweep layout {index} of seed {seed} "
                                          f"({data['layout']['plan']} plan)")
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "layout.toml"
            path.write_text(layout_toml(data))
            try:
                load_scenario(path, mission="I")
            except ScenarioError:
                continue
        data["layout"]["attempts"] = attempt + 1
        return data
    raise RuntimeError(f"no valid mission I layout drawn for seed {seed}, index {index} "
                       "in 50 attempts")
