"""Accuracy and cost of the navigation stack on a synthetic 6 m x 6 m room.

Scans come from the kinematic simulator's ray caster (360 rays, 1 cm range noise). Reports:

* ``icp_<method>_*``: translation / rotation error of :func:`match_scans` recovering random
  motions (up to 0.2 m, 0.3 rad, from a guess 30 % off), median and max, and its time,
* ``grid_integrate_ms``: one scan into a 140 x 140 grid of 5 cm cells,
* ``costmap_ms``, ``frontiers_ms``: cost map and frontier search on the mapped room,
* ``plan_ms``: OMPL RRTConnect + simplification across the room (median, max),
* ``dwa_ms``: one DWA cycle (231 samples x 16 steps, scan obstacles), median and max.

Usage::

    python benchmarks/navigation.py [--cases 40] [--json FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time

import numpy as np

from taskprio.navigation import (
    CostMap,
    DynamicWindow,
    FrontierExplorer,
    OccupancyGrid,
    PathPlanner,
    match_scans,
    scan_points,
)
from taskprio.navigation.scan_matching import compose, relative
from taskprio.robots.params import TURTLEBOT
from taskprio.sim.kinematic import KinematicSim
from taskprio.sim.world import CylinderObstacle, Wall, World

LIDAR = (TURTLEBOT.lidar_x, 0.0, 0.0)


def bench_room() -> World:
    """Outer walls, a centre block (a loop), a dead end and two posts."""
    walls = (
        Wall((0, 0), (6, 0)), Wall((6, 0), (6, 6)), Wall((6, 6), (0, 6)), Wall((0, 6), (0, 0)),
        Wall((2, 2), (4, 2)), Wall((4, 2), (4, 4)), Wall((2, 4), (3.2, 4)),
        Wall((1.5, 4.8), (1.5, 6)),
    )
    return World(walls=walls, obstacles=(CylinderObstacle((1.0, 1.0), 0.12),
                                         CylinderObstacle((5.0, 5.0), 0.15)))


def scan_at(world: World, pose: np.ndarray, seed: int):
    w = dataclasses.replace(world, start_pose=tuple(map(float, pose)), lidar_noise=0.01, seed=seed)
    return KinematicSim(w).lidar_scan()


def _free_pose(rng: np.random.Generator) -> np.ndarray:
    """A random pose in the corridor around the centre block, clear of walls and posts."""
    while True:
        p = np.array([rng.uniform(0.5, 5.5), rng.uniform(0.5, 5.5), rng.uniform(-math.pi, math.pi)])
        in_block = 1.6 < p[0] < 4.4 and 1.6 < p[1] < 4.4
        near_post = min(np.hypot(p[0] - 1.0, p[1] - 1.0), np.hypot(p[0] - 5.0, p[1] - 5.0)) < 0.5
        dead_end = abs(p[0] - 1.5) < 0.4 and p[1] > 4.5
        if not (in_block or near_post or dead_end):
            return p


def bench_icp(world: World, cases: int) -> dict[str, float]:
    rng = np.random.default_rng(1)
    data = []
    for k in range(cases):
        a = _free_pose(rng)
        d = np.array([rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(-0.3, 0.3)])
        b = compose(a, d)
        if not (0.5 < b[0] < 5.5 and 0.5 < b[1] < 5.5):
            continue
        data.append((scan_points(scan_at(world, a, k), LIDAR),
                     scan_points(scan_at(world, b, 1000 + k), LIDAR), d))
    out: dict[str, float] = {"icp_cases": len(data)}
    for method in ("gicp", "point_to_line"):
        t_err, r_err, times = [], [], []
        for pa, pb, d in data:
            t0 = time.perf_counter()
            m = match_scans(pa, pb, 0.7 * d, method=method)
            times.append(time.perf_counter() - t0)
            e = relative(d, m.transform)
            t_err.append(math.hypot(e[0], e[1]))
            r_err.append(abs(math.degrees(e[2])))
        out[f"icp_{method}_err_mm_median"] = 1e3 * float(np.median(t_err))
        out[f"icp_{method}_err_mm_max"] = 1e3 * float(np.max(t_err))
        out[f"icp_{method}_err_deg_median"] = float(np.median(r_err))
        out[f"icp_{method}_err_deg_max"] = float(np.max(r_err))
        out[f"icp_{method}_ms_median"] = 1e3 * float(np.median(times))
    return out


def bench_mapping_planning(world: World) -> dict[str, float]:
    poses = [(1.0, 1.5, 0.3), (3.0, 1.0, 0.0), (5.0, 3.0, 1.5), (3.0, 5.0, 3.0),
             (1.0, 3.0, -1.5), (2.5, 5.3, 0.0), (0.8, 5.5, 0.0), (5.2, 0.6, 2.0)]
    grid = OccupancyGrid((-0.5, -0.5), (7.0, 7.0))
    times = []
    for k, p in enumerate(poses):
        scan = scan_at(world, np.array(p), k)
        t0 = time.perf_counter()
        grid.integrate_scan(p, scan, LIDAR)
        times.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    cm = CostMap(grid)
    t1 = time.perf_counter()
    FrontierExplorer().select_goal(grid, cm, np.array([1.0, 1.5]))
    t2 = time.perf_counter()
    planner = PathPlanner()
    plan_times = []
    for start, goal in [((1.0, 1.5), (5.0, 5.5)), ((1.0, 1.5), (0.8, 5.5)),
                        ((5.2, 0.6), (2.5, 5.3)), ((3.0, 1.0), (5.0, 3.0))] * 3:
        t = time.perf_counter()
        plan = planner.plan(cm, start, goal)
        plan_times.append(time.perf_counter() - t)
        if not plan.ok:
            raise RuntimeError(f"benchmark plan {start} -> {goal} failed: {plan.message}")
    return {
        "grid_integrate_ms": 1e3 * float(np.median(times)),
        "costmap_ms": 1e3 * (t1 - t0),
        "frontiers_ms": 1e3 * (t2 - t1),
        "plan_ms_median": 1e3 * float(np.median(plan_times)),
        "plan_ms_max": 1e3 * float(np.max(plan_times)),
    }


def bench_dwa(world: World) -> dict[str, float]:
    sim = KinematicSim(dataclasses.replace(world, start_pose=(1.0, 1.5, 0.0)))
    dwa = DynamicWindow()
    dwa.set_path(np.column_stack([np.linspace(1.0, 5.0, 41), np.full(41, 1.2)]))
    times = []
    for _ in range(100):
        pose, scan = sim.ground_truth_pose(), sim.lidar_scan()
        t0 = time.perf_counter()
        cmd = dwa.step(pose, scan)
        times.append(time.perf_counter() - t0)
        sim.command_base_velocity(cmd.v, cmd.w)
        sim.advance(dwa.config.dt)
    return {"dwa_ms_median": 1e3 * float(np.median(times)),
            "dwa_ms_max": 1e3 * float(np.max(times))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", type=int, default=40, help="ICP cases")
    ap.add_argument("--json", help="write the figures to this file")
    args = ap.parse_args()
    world = bench_room()
    figures = {**bench_icp(world, args.cases), **bench_mapping_planning(world),
               **bench_dwa(world)}
    for k, v in figures.items():
        print(f"{k:32s} {v:10.3f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(figures, f, indent=2)


if __name__ == "__main__":
    main()
