"""Synthetic worlds for the navigation tests: rooms with walls and posts, scans from the
kinematic simulator's ray caster (so the tests use the real LaserScan conventions)."""

from __future__ import annotations

import dataclasses

import numpy as np

from taskprio.interface import LaserScan
from taskprio.sim.kinematic import KinematicSim
from taskprio.sim.world import CylinderObstacle, Wall, World


def room(inner: bool = True) -> World:
    """A 6 m x 6 m room (x, y in [0, 6]) with an inner wall, an L and two posts: a
    corridor, a loop around the centre block and a dead end."""
    walls = [
        Wall((0, 0), (6, 0)), Wall((6, 0), (6, 6)), Wall((6, 6), (0, 6)), Wall((0, 6), (0, 0)),
    ]
    obstacles = []
    if inner:
        walls += [
            Wall((2, 2), (4, 2)), Wall((4, 2), (4, 4)), Wall((2, 4), (3.2, 4)),  # centre block
            Wall((1.5, 4.8), (1.5, 6)),  # dead end in the north-west corner
            Wall((4.8, 0), (4.8, 1.2)),
        ]
        obstacles = [CylinderObstacle((1.0, 1.0), 0.12), CylinderObstacle((5.0, 5.0), 0.15)]
    return World(walls=tuple(walls), obstacles=tuple(obstacles))


def square_room(size: float = 3.0) -> World:
    """An empty ``size`` x ``size`` room (x, y in [0, size]): the same under quarter turns
    about its centre, so a heading guess off by tens of degrees can match a wrong wall."""
    s = float(size)
    return World(walls=(Wall((0, 0), (s, 0)), Wall((s, 0), (s, s)), Wall((s, s), (0, s)),
                        Wall((0, s), (0, 0))))


def scan_at(world: World, pose: np.ndarray, noise: float = 0.0, seed: int = 0) -> LaserScan:
    """The lidar scan of a robot at the true ``pose`` (x, y, theta) in ``world``."""
    w = dataclasses.replace(
        world, start_pose=tuple(float(v) for v in pose), lidar_noise=noise, seed=seed
    )
    return KinematicSim(w).lidar_scan()


def wall_distance(world: World, points: np.ndarray) -> np.ndarray:
    """Distance of each point (n x 2) to the nearest wall surface or post surface, m."""
    pts = np.asarray(points, dtype=float)
    best = np.full(len(pts), np.inf)
    for wall in world.walls:
        a, b = np.asarray(wall.start), np.asarray(wall.end)
        d = b - a
        t = np.clip(((pts - a) @ d) / (d @ d), 0.0, 1.0)
        dist = np.linalg.norm(pts - (a + t[:, None] * d), axis=1) - 0.5 * wall.thickness
        best = np.minimum(best, dist)
    for ob in world.obstacles:
        dist = np.linalg.norm(pts - np.asarray(ob.centre), axis=1) - ob.radius
        best = np.minimum(best, dist)
    return best


def true_grid(world: World, origin=(-0.5, -0.5), size=(7.0, 7.0), resolution: float = 0.05):
    """An occupancy grid with every cell known: occupied where a wall or post covers the
    cell centre (within half a cell), free elsewhere."""
    from taskprio.navigation.occupancy_grid import OccupancyGrid

    grid = OccupancyGrid(origin, size, resolution)
    rows, cols = np.indices(grid.shape)
    centres = grid.cell_to_world(np.column_stack([rows.ravel(), cols.ravel()]))
    inside = wall_distance(world, centres) <= 0.5 * resolution
    grid.log_odds[:] = np.where(inside, grid.clamp, -grid.clamp).reshape(grid.shape)
    return grid
