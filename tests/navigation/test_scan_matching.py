"""ICP on synthetic scans from the kinematic simulator's ray caster."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taskprio.interface import LaserScan
from taskprio.navigation.scan_matching import (
    ScanMatchError,
    compose,
    invert,
    match_scans,
    relative,
    scan_points,
    surface_normals,
)
from taskprio.robots.params import TURTLEBOT
from tests.navigation.rooms import room, scan_at

LIDAR = (TURTLEBOT.lidar_x, 0.0, 0.0)


def _cases(n: int, seed: int = 7):
    rng = np.random.default_rng(seed)
    w = room()
    out = []
    for k in range(n):
        a = np.array([rng.uniform(0.6, 1.7), rng.uniform(2.6, 3.6), rng.uniform(-math.pi, math.pi)])
        d = np.array([rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(-0.3, 0.3)])
        b = compose(a, d)
        pa = scan_points(scan_at(w, a, noise=0.01, seed=k), LIDAR)
        pb = scan_points(scan_at(w, b, noise=0.01, seed=100 + k), LIDAR)
        out.append((pa, pb, d))
    return out


@pytest.mark.parametrize("method", ["gicp", "point_to_line"])
def test_icp_recovers_known_motion(method):
    for pa, pb, d in _cases(6):
        # Odometry-like guess: 30 % of the motion wrong.
        m = match_scans(pa, pb, 0.7 * d, method=method)
        err = relative(d, m.transform)
        assert math.hypot(err[0], err[1]) < 0.01, (method, d, m)
        assert abs(math.degrees(err[2])) < 0.5, (method, d, m)
        assert m.converged and m.acceptable()


def test_fitness_rejects_unrelated_scans():
    w = room()
    a = scan_points(scan_at(w, np.array([1.0, 3.0, 0.0])), LIDAR)
    b = scan_points(scan_at(w, np.array([5.0, 5.0, 2.0])), LIDAR)
    m = match_scans(a, b)
    assert not m.acceptable()


def test_pose_algebra_round_trip():
    a, b = np.array([1.0, -2.0, 2.5]), np.array([0.3, 0.1, -3.0])
    assert np.allclose(compose(a, relative(a, b)), b)
    assert np.allclose(compose(a, invert(a)), 0.0, atol=1e-12)


def _scan(ranges) -> LaserScan:
    r = np.asarray(ranges, dtype=float)
    return LaserScan(-math.pi, 2 * math.pi / len(r), r, 0.15, 12.0, 0.0)


def test_empty_and_nan_scans_raise_clear_errors():
    with pytest.raises(ScanMatchError, match=r"0 valid ranges of 360.*no return: 360"):
        scan_points(_scan(np.full(360, np.inf)))
    with pytest.raises(ScanMatchError, match="NaN: 360"):
        scan_points(_scan(np.full(360, np.nan)))
    good = scan_points(scan_at(room(), np.array([1.0, 3.0, 0.0])))
    with pytest.raises(ScanMatchError, match="source points has 3 points"):
        match_scans(good, good[:3])
    with pytest.raises(ScanMatchError, match="non-finite"):
        match_scans(good, np.vstack([good, [np.nan, 0.0]]))
    with pytest.raises(ScanMatchError, match="initial transform"):
        match_scans(good, good, (0.0, np.inf, 0.0))
    with pytest.raises(ScanMatchError, match="unknown scan matching method"):
        match_scans(good, good, method="ndt")


def test_partly_nan_scan_drops_bad_ranges():
    scan = scan_at(room(), np.array([1.0, 3.0, 0.0]))
    r = scan.ranges.copy()
    r[::3] = np.nan
    pts = scan_points(LaserScan(scan.angle_min, scan.angle_increment, r, scan.range_min,
                                scan.range_max, 0.0))
    assert len(pts) == 240 and np.all(np.isfinite(pts))


def _corridor():
    from taskprio.sim.world import Wall, World

    # A corridor 1.2 m wide and 40 m long: the lidar (8 m) never sees its ends.
    return World(walls=(Wall((-20.0, -0.6), (20.0, -0.6)), Wall((-20.0, 0.6), (20.0, 0.6))))


@pytest.mark.parametrize("method", ["gicp", "point_to_line"])
def test_corridor_match_is_loose_along_the_corridor_only(method):
    sigmas = (0.01, 0.01, 0.005)
    w = _corridor()
    d = np.array([0.2, 0.05, 0.05])
    pa = scan_points(scan_at(w, np.zeros(3), noise=0.01, seed=1), LIDAR, max_range=8.0)
    pb = scan_points(scan_at(w, d, noise=0.01, seed=2), LIDAR, max_range=8.0)
    m = match_scans(pa, pb, d, method=method)
    cov = m.covariance(sigmas)
    sd = np.sqrt(np.diag(cov))
    # Across the corridor and in rotation the walls pin the match down; along it they
    # do not: the covariance says so (and the degeneracy flags it).
    assert sd[1] == pytest.approx(0.01, rel=0.2) and sd[2] < 0.02
    assert sd[0] > 5 * sd[1]
    assert m.degeneracy() < 0.05
    assert np.all(np.linalg.eigvalsh(cov) > 0) and np.all(np.linalg.eigvalsh(cov) <= 1.0 + 1e-9)
    # In the room (walls facing every way) every direction is constrained.
    a, b = np.array([3.0, 1.0, 0.0]), np.array([3.2, 1.05, 0.05])
    pa = scan_points(scan_at(room(), a, noise=0.01, seed=3), LIDAR)
    pb = scan_points(scan_at(room(), b, noise=0.01, seed=4), LIDAR)
    m = match_scans(pa, pb, relative(a, b), method=method)
    sd = np.sqrt(np.diag(m.covariance(sigmas)))
    assert m.degeneracy() > 0.3
    assert np.all(sd[:2] < 0.02) and sd[2] < 0.02


def test_covariance_without_information_is_the_loosest_and_bad_sigmas_raise():
    pa = scan_points(scan_at(room(), np.array([3.0, 1.0, 0.0])), LIDAR)
    m = match_scans(pa, pa)
    blank = type(m)(m.transform, 0.0, math.inf, False, 0, 0, 0, 0.05)
    assert np.allclose(blank.covariance((0.01, 0.01, 0.01), max_sigma=0.5), np.eye(3) * 0.25)
    assert blank.degeneracy() == 0.0
    with pytest.raises(ScanMatchError, match="positive"):
        m.covariance((0.01, 0.0, 0.01))


def _thin_wall(thickness: float = 0.05):
    from taskprio.sim.world import Wall, World

    # A 6 m x 6 m room split at y = 3 by a thin wall with a 1 m door in the middle.
    return World(walls=(
        Wall((0, 0), (6, 0)), Wall((6, 0), (6, 6)), Wall((6, 6), (0, 6)), Wall((0, 6), (0, 0)),
        Wall((0, 3), (2.5, 3), thickness=thickness), Wall((3.5, 3), (6, 3), thickness=thickness),
    ))


def test_facing_surfaces_keep_a_thin_walls_two_faces_apart():
    # The target sees the thin wall's south face, the source (a metre on, through the
    # door) its north face, 5 cm away: paired with each other they pull the match across
    # the wall; paired only with surfaces that face the same way they do not (the
    # point-to-line solver, the one SLAM uses; GICP's solver does not take the test).
    method = "point_to_line"
    w = _thin_wall()
    a, b = np.array([3.0, 2.5, 1.57]), np.array([3.0, 3.5, 1.57])
    pa = scan_points(scan_at(w, a, noise=0.003, seed=1), LIDAR)
    pb = scan_points(scan_at(w, b, noise=0.003, seed=2), LIDAR)
    truth = relative(a, b)
    plain = match_scans(pa, pb, truth, method="point_to_line")
    facing = match_scans(pa, pb, truth, method=method,
                         target_normals=surface_normals(pa, LIDAR[:2]),
                         source_normals=surface_normals(pb, LIDAR[:2]))
    err_plain = relative(truth, plain.transform)
    err = relative(truth, facing.transform)
    assert math.hypot(err_plain[0], err_plain[1]) > 0.005  # the bias this guards against
    assert math.hypot(err[0], err[1]) < 0.002 and abs(err[2]) < 0.002, (method, err)
    # The opposite face is no inlier any more: the fitness says how much really matched.
    assert facing.fitness < plain.fitness
    # Without a thin wall the facing test changes nothing: the room's walls face inwards.
    pa = scan_points(scan_at(room(), np.array([3.0, 1.0, 0.0]), noise=0.003, seed=3), LIDAR)
    pb = scan_points(scan_at(room(), np.array([3.2, 1.05, 0.05]), noise=0.003, seed=4), LIDAR)
    d = relative(np.array([3.0, 1.0, 0.0]), np.array([3.2, 1.05, 0.05]))
    m = match_scans(pa, pb, d, method=method, target_normals=surface_normals(pa, LIDAR[:2]),
                    source_normals=surface_normals(pb, LIDAR[:2]))
    assert np.allclose(m.transform[:2], d[:2], atol=0.003) and m.acceptable()


def test_normals_must_come_together_and_fit_their_points():
    pa = scan_points(scan_at(room(), np.array([3.0, 1.0, 0.0])), LIDAR)
    normals = surface_normals(pa, LIDAR[:2])
    # Unit normals facing the lidar.
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0)
    assert np.all(np.einsum("ij,ij->i", normals, np.asarray(LIDAR[:2]) - pa) > 0)
    with pytest.raises(ScanMatchError, match="both target_normals and source_normals"):
        match_scans(pa, pa, source_normals=normals)
    with pytest.raises(ScanMatchError, match="one row per point"):
        match_scans(pa, pa, target_normals=normals[:3], source_normals=normals)
    with pytest.raises(ScanMatchError, match="viewpoint"):
        surface_normals(pa, (0.0, np.nan))
