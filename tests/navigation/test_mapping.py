"""Occupancy grid, cost map and frontiers."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from taskprio.navigation.costmap import CostMap
from taskprio.navigation.frontiers import FrontierExplorer, explored_fraction, find_frontiers
from taskprio.navigation.occupancy_grid import OccupancyGrid
from taskprio.robots.params import TURTLEBOT
from tests.navigation.rooms import room, scan_at, true_grid, wall_distance

LIDAR = (TURTLEBOT.lidar_x, 0.0, 0.0)
POSES = [(1.2, 1.4, 0.3), (3.0, 1.2, 0.0), (5.0, 3.0, 1.5), (3.0, 5.0, 3.0), (1.0, 3.0, -1.5),
         (2.5, 5.3, 0.0), (0.8, 5.5, 0.0), (5.2, 0.6, 2.0), (3.0, 3.0, 0.0)]


def _mapped(poses=POSES) -> tuple[OccupancyGrid, object]:
    w = room()
    g = OccupancyGrid((-0.5, -0.5), (7.0, 7.0))
    for p in poses:
        g.integrate_scan(p, scan_at(w, np.array(p), noise=0.01), LIDAR)
    return g, w


def test_grid_from_known_poses_matches_the_walls():
    g, w = _mapped()
    truth = true_grid(w)
    occ = g.occupied()
    # Precision: occupied cells lie on walls. Recall: the seen wall cells are occupied.
    d = wall_distance(w, g.occupied_points())
    assert np.mean(d < 0.05) > 0.98
    true_occ = truth.occupied()
    near = np.zeros_like(occ)
    near[1:-1, 1:-1] = occ[1:-1, 1:-1] | occ[2:, 1:-1] | occ[:-2, 1:-1] | occ[1:-1, 2:] | occ[
        1:-1, :-2]
    assert np.mean(near[true_occ]) > 0.8
    # No free cell inside a wall; most of the floor is known free.
    free_pts = g.cell_to_world(np.argwhere(g.free()))
    assert np.mean(wall_distance(w, free_pts) < -0.01) < 0.002
    centres = truth.cell_to_world(np.argwhere(np.ones(truth.shape, bool)))
    inside = np.all((centres > 0.05) & (centres < 5.95), axis=1)
    floor = (inside & (wall_distance(w, centres) > 0.05)).reshape(truth.shape)
    assert explored_fraction(g, floor) > 0.9

def test_a_thin_wall_seen_along_its_length_stays_occupied():
    """Driving alongside a thin wall, the rays to its far stretches graze it and pass through
    the cells of its near stretch: a burst of such scans leaves those cells free in the
    clamped log-odds although many rays ended in them. The hit count keeps them occupied,
    so a plan over unknown-is-free space cannot go through the wall (it did, in a mission I
    layout with a place behind a long wall)."""
    from taskprio.sim.world import Wall, World

    w = World(walls=(Wall((0.0, 1.12), (6.0, 1.12), thickness=0.05),))
    poses = [(x, 1.42, 0.0) for x in np.arange(0.5, 5.6, 0.25)]
    poses += [(x, 1.42, np.pi) for x in np.arange(5.5, 0.4, -0.25)]
    scans = [scan_at(w, np.array(p), noise=0.01, seed=i) for i, p in enumerate(poses)]
    # The wall's face (y = 1.145) lies low in its row of cells ([1.126, 1.176)), and the
    # poses the scans are put at carry a SLAM-sized error.
    rng = np.random.default_rng(3)
    est = [np.array(p) + rng.normal(0.0, [0.005, 0.005, 0.002]) for p in poses]
    counted = OccupancyGrid((-0.5, -0.524), (7.0, 3.0))
    log_odds_only = OccupancyGrid((-0.5, -0.524), (7.0, 3.0), min_hits=0)
    for p, s in zip(est, scans, strict=True):
        counted.integrate_scan(p, s, LIDAR)
        log_odds_only.integrate_scan(p, s, LIDAR)
    xs = np.arange(1.0, 5.0, 0.05) + 0.025
    wall_cells = np.stack([xs, np.full_like(xs, 1.12)], axis=1)

    def blocked(g: OccupancyGrid) -> np.ndarray:
        # Each column across the wall holds an occupied cell.
        c = g.world_to_cell(wall_cells)
        occ = g.occupied()
        return occ[c[:, 0], c[:, 1]] | occ[c[:, 0], c[:, 1] - 1] | occ[c[:, 0], c[:, 1] + 1]

    assert not blocked(log_odds_only).all()  # the failure this guards against
    assert blocked(counted).all()
    # The free side stays free: no cell 10 cm or more off the wall is occupied.
    occ_pts = counted.occupied_points()
    assert np.all(np.abs(occ_pts[:, 1] - 1.12) < 0.08)
    # Over unknown-is-free space the way to the other side goes round an end of the wall.
    opt = CostMap(counted, unknown_is_free=True)
    way = opt.path_distance(np.array([3.0, 1.42]))[tuple(opt.cells(np.array([3.0, 0.6]))[0])]
    assert way > 5.0


def test_reflective_cells_need_enough_hits_and_ratio():
    g = OccupancyGrid((0.0, 0.0), (1.0, 1.0), min_hits=3, reflect_ratio=0.25)
    g.hits[2, 2], g.passes[2, 2] = 3, 9      # 25 %: a wall seen at grazing angles
    g.hits[3, 3], g.passes[3, 3] = 2, 0      # too few returns
    g.hits[4, 4], g.passes[4, 4] = 3, 10     # under a quarter: noise in front of a wall
    g.log_odds[2, 2] = -5.0                  # the log-odds says free
    assert g.occupied()[2, 2] and not g.free()[2, 2]
    assert not g.occupied()[3, 3] and not g.occupied()[4, 4]
    with pytest.raises(ValueError, match="reflect_ratio"):
        OccupancyGrid((0.0, 0.0), (1.0, 1.0), reflect_ratio=0.0)


def test_rebuild_equals_fresh_integration_and_reset():
    g, w = _mapped(POSES[:3])
    scans = [scan_at(w, np.array(p), noise=0.01) for p in POSES[:3]]
    other = OccupancyGrid((-0.5, -0.5), (7.0, 7.0))
    other.rebuild(POSES[:3], scans, LIDAR)
    assert np.allclose(g.log_odds, other.log_odds)
    assert (g.hits == other.hits).all() and (g.passes == other.passes).all()
    other.reset()
    assert other.unknown().all() and not other.hits.any() and not other.passes.any()


def test_costmap_inflation():
    g = OccupancyGrid((0, 0), (2, 2))
    g.log_odds[:] = -5.0
    g.log_odds[20, 20] = 5.0  # one obstacle cell at (1.025, 1.025)
    cm = CostMap(g, footprint_radius=0.2, safety_margin=0.05, inflation_radius=0.5)
    assert cm.is_lethal(np.array([[1.1, 1.0]]))[0]
    inside_margin = np.array([[1.22, 1.0]])  # 0.2 m from the obstacle cell
    assert not cm.is_lethal(inside_margin)[0] and not cm.is_traversable(inside_margin)[0]
    assert cm.is_traversable(np.array([[1.27, 1.0]]))[0]
    assert cm.cost[20, 26] > cm.cost[20, 28] > 0.0 and cm.cost[20, 31] == 0.0
    assert not cm.is_traversable(np.array([[5.0, 5.0]]))[0]  # outside the grid


def _hand_grid() -> OccupancyGrid:
    """4 x 3 m: known free left part x < 2 m, unknown right; walls around the free part
    with an opening at y in [1, 2]; a closed pocket of unknown in the free part."""
    g = OccupancyGrid((0, 0), (4, 3))
    g.log_odds[:40, :] = -5.0
    g.log_odds[0, :] = g.log_odds[:41, 0] = g.log_odds[:41, -1] = 5.0
    g.log_odds[40, :20] = g.log_odds[40, 40:] = 5.0  # opening in the wall x = 2
    g.log_odds[10:13, 10:13] = 0.0  # a 3-cell unknown speck: too small to matter
    return g


def test_frontiers_on_a_hand_made_grid():
    g = _hand_grid()
    cm = CostMap(g)
    fr = find_frontiers(g, cm, np.array([1.0, 1.5]), min_cluster_size=5)
    assert len(fr) == 1
    f = fr[0]
    assert 1.9 < f.centroid[0] < 2.0 and 1.0 < f.centroid[1] < 2.0
    assert f.goal is not None and cm.is_traversable(f.goal)[0]
    assert np.linalg.norm(f.goal - f.centroid) <= 0.6


def test_explorer_blacklist_and_completion():
    g = _hand_grid()
    cm = CostMap(g)
    ex = FrontierExplorer()
    f = ex.select_goal(g, cm, np.array([1.0, 1.5]))
    assert f is not None
    ex.blacklist(f.goal)
    assert ex.select_goal(g, cm, np.array([1.0, 1.5])) is None
    assert ex.complete(g, cm, np.array([1.0, 1.5]))
    with pytest.raises(ValueError, match="finite"):
        ex.blacklist(np.array([np.nan, 0.0]))


def test_frontier_behind_a_closed_wall_is_unreachable():
    g = _hand_grid()
    g.log_odds[40, :] = 5.0  # close the opening: unknown space behind a wall
    g.log_odds[41:, :] = -5.0
    g.log_odds[41:, 30] = 0.0  # a frontier on the far side, not reachable
    cm = CostMap(g)
    ex = FrontierExplorer()
    assert ex.select_goal(g, cm, np.array([1.0, 1.5])) is None
    assert any(f.goal is None for f in ex.frontiers)


def test_fully_known_grid_is_complete():
    g = true_grid(room())
    assert FrontierExplorer().complete(g, CostMap(g), np.array([1.0, 3.0]))


def test_costmap_keeps_clear_of_unknown_space():
    g = OccupancyGrid((0, 0), (2, 2))
    g.log_odds[:20, :] = -5.0  # x < 1 m known free, the rest unknown
    cm = CostMap(g, footprint_radius=0.2, safety_margin=0.05)
    assert cm.is_traversable(np.array([[0.6, 1.0]]))[0]
    assert not cm.is_traversable(np.array([[0.85, 1.0]]))[0]  # unknown may hide a wall
    assert not cm.is_lethal(np.array([[0.85, 1.0]]))[0]
    optimistic = CostMap(g, footprint_radius=0.2, safety_margin=0.05, unknown_is_free=True)
    assert optimistic.is_traversable(np.array([[0.85, 1.0], [1.5, 1.0]])).all()
    # The room a spot has: no wall known, but unknown space 0.15 m off counts as one.
    p = np.array([[0.85, 1.0]])
    assert cm.clearance(p)[0] > 1.0 and cm.guarded_clearance(p)[0] == pytest.approx(0.15)
    assert optimistic.guarded_clearance(p)[0] == optimistic.clearance(p)[0]


# ----------------------------------------------------------------------------- cleared areas
BOX_XY = np.array([1.5, 1.5])


def _box_room(with_box: bool):
    from taskprio.sim.world import Box
    from tests.navigation.rooms import square_room

    w = square_room(3.0)
    if with_box:
        w = dataclasses.replace(w, boxes=(Box("box", (0.1, 0.1, 0.12), (*BOX_XY, -0.06)),))
    return w


def _box_cells(g: OccupancyGrid, radius: float = 0.15) -> np.ndarray:
    pts = g.occupied_points()
    return pts[np.linalg.norm(pts - BOX_XY, axis=1) < radius]


def test_a_cleared_disc_forgets_a_picked_box_and_a_new_one_shows_again():
    seen = [(0.6, 0.8, 0.5), (2.4, 0.7, 2.3), (2.3, 2.4, -2.2), (0.7, 2.2, -0.7)]
    with_box = _box_room(True)
    g = OccupancyGrid((-0.5, -0.5), (4.0, 4.0))
    for i, p in enumerate(seen):
        g.integrate_scan(p, scan_at(with_box, np.array(p), noise=0.01, seed=i), LIDAR)
    walls = len(g.occupied_points()) - len(_box_cells(g))
    assert len(_box_cells(g)) >= 4  # the box is in the map
    cleared = g.clear_disc(BOX_XY, 0.116)
    assert cleared >= 15
    assert len(_box_cells(g)) == 0
    c = g.world_to_cell(BOX_XY)[0]
    assert g.free()[c[0], c[1]]
    assert len(g.occupied_points()) == walls  # the walls 1.5 m off are untouched
    # Something put there later is mapped again after a few scans.
    for i, p in enumerate(seen + seen):
        g.integrate_scan(p, scan_at(with_box, np.array(p), noise=0.01, seed=10 + i), LIDAR)
    assert len(_box_cells(g)) >= 4
    for bad in (np.nan, -0.1):
        with pytest.raises(ValueError, match="clearing radius"):
            g.clear_disc(BOX_XY, bad)
    with pytest.raises(ValueError, match="clearing centre"):
        g.clear_disc([np.nan, 1.0], 0.1)


def test_a_rebuild_keeps_a_cleared_box_away_that_earlier_keyframes_saw():
    """A loop closure rebuilds the grid from every keyframe: those from before a pick saw
    the box, and a few scans since do not outweigh them (mission I closed the only passage
    to a place location so, at the spot an object had been picked from)."""
    before = [(0.6, 0.8, 0.5), (2.4, 0.7, 2.3), (2.3, 2.4, -2.2), (0.7, 2.2, -0.7),
              (0.6, 1.5, 0.0)]
    after = [(0.6, 1.2, 0.0)]
    with_box, without = _box_room(True), _box_room(False)
    scans = [scan_at(with_box, np.array(p), noise=0.01, seed=i) for i, p in enumerate(before)]
    scans += [scan_at(without, np.array(p), noise=0.01, seed=9) for p in after]
    poses = before + after
    plain = OccupancyGrid((-0.5, -0.5), (4.0, 4.0))
    plain.rebuild(poses, scans, LIDAR)
    assert len(_box_cells(plain)) > 0  # the failure this guards against
    kept = OccupancyGrid((-0.5, -0.5), (4.0, 4.0))
    kept.rebuild(poses, scans, LIDAR, clearings=[(len(before), BOX_XY, 0.116)])
    assert len(_box_cells(kept)) == 0
    assert len(kept.occupied_points()) == len(plain.occupied_points()) - len(_box_cells(plain))
    # A clearing past the last keyframe comes at the end; one at 0 is undone by the scans.
    late = OccupancyGrid((-0.5, -0.5), (4.0, 4.0))
    late.rebuild(poses, scans, LIDAR, clearings=[(99, BOX_XY, 0.116)])
    assert len(_box_cells(late)) == 0
    early = OccupancyGrid((-0.5, -0.5), (4.0, 4.0))
    early.rebuild(poses, scans, LIDAR, clearings=[(0, BOX_XY, 0.116)])
    assert len(_box_cells(early)) >= len(_box_cells(plain)) - 1 > 0
