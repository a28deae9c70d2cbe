"""Evaluation of mission I against the simulator's ground truth: explored fraction, map
F1 score, absolute trajectory errors of SLAM and dead reckoning, wall clearance.

Only for simulated robots (the world's walls and the true poses are needed); the figures
go into ``summary.json``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import ndimage

from taskprio.navigation import OccupancyGrid
from taskprio.sim.world import World

__all__ = ["absolute_trajectory_error", "map_scores", "report", "wall_distance"]


def wall_distance(world: World, points: np.ndarray) -> np.ndarray:
    """Distance of each point (n x 2, m) to the nearest wall or post surface (negative
    inside one), m."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    best = np.full(len(pts), np.inf)
    for wall in world.walls:
        a, b = np.asarray(wall.start), np.asarray(wall.end)
        d = b - a
        t = np.clip(((pts - a) @ d) / (d @ d), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(pts - (a + t[:, None] * d), axis=1)
                          - 0.5 * wall.thickness)
    for ob in world.obstacles:
        best = np.minimum(best, np.linalg.norm(pts - np.asarray(ob.centre), axis=1) - ob.radius)
    return best


def absolute_trajectory_error(estimate: np.ndarray, truth: np.ndarray) -> float:
    """RMS position error between two trajectories sampled at the same times (``n x >= 3``
    rows ``[t, x, y, ...]``), m."""
    e, g = np.asarray(estimate), np.asarray(truth)
    n = min(len(e), len(g))
    if n == 0:
        return math.nan
    return float(np.sqrt(np.mean(np.sum((e[:n, 1:3] - g[:n, 1:3]) ** 2, axis=1))))


def map_scores(grid: OccupancyGrid, world: World, start_xy: np.ndarray) -> dict[str, float]:
    """``explored_fraction`` (true free floor reachable from the start, more than two cells
    from any wall, that the map knows as free) and ``map_f1`` (occupied cells against the
    true walls that border that floor, one cell of tolerance)."""
    rows, cols = np.indices(grid.shape)
    centres = grid.cell_to_world(np.column_stack([rows.ravel(), cols.ravel()]))
    dist = wall_distance(world, centres).reshape(grid.shape)
    res = grid.resolution
    true_occ = dist <= 0.5 * res
    labels, _ = ndimage.label(~true_occ)
    start = grid.world_to_cell(start_xy)[0]
    floor = labels == labels[start[0], start[1]]
    inner = floor & (dist > 2 * res)
    explored = float((grid.free() & inner).sum() / max(int(inner.sum()), 1))
    # Walls that border the reachable floor (the ones a robot there can see).
    near_floor = ndimage.binary_dilation(floor, iterations=2)
    truth = true_occ & near_floor
    pred = grid.occupied()
    precision = float((pred & ndimage.binary_dilation(true_occ)).sum() / max(int(pred.sum()), 1))
    recall = float((truth & ndimage.binary_dilation(pred)).sum() / max(int(truth.sum()), 1))
    f1 = 0.0 if precision + recall == 0 else 2 * precision * recall / (precision + recall)
    return {"explored_fraction": explored, "map_f1": f1, "map_precision": precision,
            "map_recall": recall}


def report(ctx: Any, nav: Any, estimator: Any, state: Any) -> None:
    """Write mission I's figures into ``ctx.extra_summary``."""
    s = ctx.extra_summary
    s["objects_total"] = len(state.wanted)
    s["objects_found"] = sorted(state.found)
    s["objects_placed"] = len(state.placed)
    s["distance_travelled_m"] = round(nav.distance, 3)
    s["slam_keyframes"] = len(estimator.slam.keyframes)
    s["slam_loop_closures"] = len(estimator.slam.loop_closures)
    if not ctx.robot.is_simulated:
        return
    world = ctx.scenario.world
    truth = np.array(estimator.true_path)
    if len(truth):
        s["slam_ate_m"] = round(absolute_trajectory_error(np.array(estimator.slam_path), truth), 4)
        s["dead_reckoning_ate_m"] = round(
            absolute_trajectory_error(np.array(estimator.odometry_path), truth), 4)
        clear = wall_distance(world, truth[:, 1:3]) - ctx.robot.params.body_radius
        s["min_wall_clearance_m"] = round(float(clear.min()), 4)
    scores = map_scores(estimator.grid, world, np.asarray(world.start_pose[:2]))
    s.update({k: round(v, 4) for k, v in scores.items()})
