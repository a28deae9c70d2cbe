"""Evaluation of mission I against the simulator's ground truth: explored fraction, map
F1 score, absolute trajectory errors of SLAM and dead reckoning, wall clearance.

Only for simulated robots (the world's walls and the true poses are needed); the figures
go into ``summary.json``.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
from scipy import ndimage

from taskprio.navigation import OccupancyGrid
from taskprio.sim.world import World

__all__ = ["absolute_trajectory_error", "footprint_wall_clearance", "map_scores", "report",
           "wall_distance"]


def wall_distance(world: World, points: np.ndarray) -> np.ndarray:
    """Distance of each point (n x 2, m) to the nearest wall or post surface (negative
    inside one), m."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    best = np.full(len(pts), np.inf)
    for wall in world.walls:
        # A wall is a rectangle (as in both simulators): its length by its thickness.
        a, b = np.asarray(wall.start, dtype=float), np.asarray(wall.end, dtype=float)
        length = float(np.linalg.norm(b - a))
        u = (b - a) / length
        rel = pts - 0.5 * (a + b)
        local = np.abs(np.column_stack([rel @ u, rel @ np.array([-u[1], u[0]])]))
        q = local - np.array([0.5 * length, 0.5 * wall.thickness])
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        best = np.minimum(best, outside + np.minimum(q.max(axis=1), 0.0))
    for ob in world.obstacles:
        best = np.minimum(best, np.linalg.norm(pts - np.asarray(ob.centre), axis=1) - ob.radius)
    return best


def footprint_wall_clearance(world: World, poses: np.ndarray, params: Any,
                             spacing: float = 0.01) -> np.ndarray:
    """Clearance of the base's footprint from the walls and posts at each pose (``n x 3``
    rows ``x, y, theta``), m (negative: overlap): the body disc and the platform rectangle
    behind it (its outline sampled every ``spacing`` m)."""
    p = np.asarray(poses, dtype=float).reshape(-1, 3)
    body = wall_distance(world, p[:, :2]) - params.body_radius
    if len(p) == 0:
        return body
    hx, hy = 0.5 * params.platform_size[0], 0.5 * params.platform_size[1]
    corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]])
    outline = []
    for a, b in itertools.pairwise(corners):
        n = max(int(np.ceil(np.linalg.norm(b - a) / spacing)), 1)
        outline.append(a + (b - a) * (np.arange(n)[:, None] / n))
    local = np.vstack(outline) + [params.platform_x, params.platform_y]
    c, s = np.cos(p[:, 2])[:, None], np.sin(p[:, 2])[:, None]
    wx = p[:, 0:1] + c * local[:, 0] - s * local[:, 1]
    wy = p[:, 1:2] + s * local[:, 0] + c * local[:, 1]
    plat = wall_distance(world, np.column_stack([wx.ravel(), wy.ravel()])).reshape(wx.shape)
    return np.minimum(body, plat.min(axis=1))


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
    s["slam_match_stats"] = dict(estimator.slam.stats)
    s["lidar_unusable_scans"] = int(getattr(estimator, "unusable_scans", 0))
    # How often the last-resort stop of whole-robot motions had to halt the base (the
    # base-clearance task keeps it off walls first).
    s["base_guard_stops"] = nav.stop_guard.stops
    if not ctx.robot.is_simulated:
        return
    world = ctx.scenario.world
    truth = np.array(estimator.true_path)
    if len(truth):
        s["slam_ate_m"] = round(absolute_trajectory_error(np.array(estimator.slam_path), truth), 4)
        s["dead_reckoning_ate_m"] = round(
            absolute_trajectory_error(np.array(estimator.odometry_path), truth), 4)
        # The whole footprint (body and platform) at every control tick's true pose.
        poses = np.array(estimator.true_poses) if estimator.true_poses else truth[:, 1:4]
        # Only poses whose body is near the closest approach can hold the minimum (the
        # platform reaches at most 8 cm farther out than the body).
        body = wall_distance(world, poses[:, :2])
        poses = poses[body <= body.min() + 0.08]
        clear = footprint_wall_clearance(world, poses, ctx.robot.params)
        s["min_wall_clearance_m"] = round(float(clear.min()), 4)
    scores = map_scores(estimator.grid, world, np.asarray(world.start_pose[:2]))
    s.update({k: round(v, 4) for k, v in scores.items()})


def draw_map(path: Any, ctx: Any, estimator: Any, state: Any) -> None:
    """``map.png``: the final SLAM map (grey: free, black: occupied, light: unknown) with,
    on a simulator, the true walls and posts overlaid; the SLAM, dead-reckoning and true
    trajectories; where each wanted object was found, its place location and (simulator)
    where it ended up."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    grid = estimator.grid
    prob = 1.0 / (1.0 + np.exp(-grid.log_odds))
    fig = Figure(figsize=(7.5, 8.0), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    x0, y0 = grid.origin
    ext = [x0, x0 + grid.shape[0] * grid.resolution, y0, y0 + grid.shape[1] * grid.resolution]
    ax.imshow(1.0 - prob.T, origin="lower", extent=ext, cmap="gray", vmin=0.0, vmax=1.0,
              interpolation="nearest")
    world = ctx.scenario.world
    if ctx.robot.is_simulated:
        for k, wall in enumerate(world.walls):
            ax.plot([wall.start[0], wall.end[0]], [wall.start[1], wall.end[1]], "-",
                    color="tab:red", lw=1.0, alpha=0.6, label="true walls" if k == 0 else None)
        for ob in world.obstacles:
            ax.add_patch(_circle(ob.centre, ob.radius, "tab:red"))
    for pts, style, label in ((estimator.true_path, "-", "true"),
                              (estimator.odometry_path, ":", "dead reckoning"),
                              (estimator.slam_path, "--", "SLAM")):
        if len(pts):
            a = np.array(pts)
            ax.plot(a[:, 1], a[:, 2], style, lw=1.0, label=f"{label} trajectory")
    for k in state.wanted:
        place = state.places[k]
        ax.plot(place[0], place[1], "s", mfc="none", mec="tab:green", ms=9)
        ax.annotate(f"place {k}", place, fontsize=7, color="tab:green",
                    xytext=(4, 4), textcoords="offset points")
        if k in state.found:
            f = state.found[k]
            ax.plot(f[0], f[1], "x", color="tab:orange", ms=7)
            ax.annotate(f"found {k}", f[:2], fontsize=7, color="tab:orange",
                        xytext=(4, -9), textcoords="offset points")
    if ctx.robot.is_simulated:
        for box in world.boxes:
            p = ctx.robot.object_position(box.name)
            ax.plot(p[0], p[1], "o", mfc="none", mec="tab:purple", ms=6)
    ax.plot([], [], "s", mfc="none", mec="tab:green", label="place locations")
    ax.plot([], [], "x", color="tab:orange", label="objects found (estimate)")
    ax.plot([], [], "o", mfc="none", mec="tab:purple", label="objects now (truth)")
    lo = np.array(world.start_pose[:2])
    known = np.argwhere(~grid.unknown())
    if len(known):
        pts = grid.cell_to_world(known)
        lo, hi = pts.min(axis=0) - 0.3, pts.max(axis=0) + 0.3
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("Mission I: SLAM map and trajectories")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=3,
              framealpha=0.8)
    fig.savefig(path, bbox_inches="tight")  # the legend sits below the axes


def _circle(centre: Any, radius: float, color: str) -> Any:
    from matplotlib.patches import Circle

    return Circle(tuple(centre), radius, fill=False, color=color, lw=1.0)
