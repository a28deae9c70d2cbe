"""Pose graph (gtsam) and keyframe SLAM: a drifting loop is corrected by a loop closure."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from taskprio.navigation.pose_graph import PoseGraph, PoseGraphError
from taskprio.navigation.scan_matching import compose, relative
from taskprio.navigation.slam import PoseGraphSlam
from tests.navigation.rooms import room, scan_at, square_room


def _square_loop(step: float = 0.05) -> np.ndarray:
    """True poses driving once around the room's centre block and back to the start."""
    corners = np.array([[1.2, 1.4], [5.0, 1.4], [5.0, 5.0], [1.0, 5.0], [1.0, 1.4], [3.0, 1.4]])
    out = []
    for a, b in itertools.pairwise(corners):
        th = math.atan2(b[1] - a[1], b[0] - a[0])
        n = int(np.hypot(*(b - a)) / step)
        out += [[*(a + (b - a) * t), th] for t in np.linspace(0, 1, n, endpoint=False)]
    return np.array(out)


def _drifting_odometry(truth: np.ndarray, seed: int = 3) -> np.ndarray:
    """Odometry with a 2 % scale error, a steady yaw bias and noise."""
    rng = np.random.default_rng(seed)
    odom = [truth[0].copy()]
    for k in range(1, len(truth)):
        d = relative(truth[k - 1], truth[k]) * np.array([1.02, 1.0, 1.0])
        d = d + np.array([0.0, 0.0, 0.004]) + rng.normal(0, 0.002, 3)
        odom.append(compose(odom[-1], d))
    return np.array(odom)


def _ate(est: np.ndarray, truth: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((est[:, :2] - truth[:, :2]) ** 2, axis=1))))


def test_pose_graph_loop_closure_corrects_drift():
    # A square of 4 x 1 m sides with odometry that turns 5 % too little at each corner.
    truth = [np.array([0.0, 0.0, 0.0])]
    odo = []
    for k in range(16):
        turn = math.pi / 2 if k % 4 == 3 else 0.0
        d = np.array([1.0, 0.0, turn])
        truth.append(compose(truth[-1], d))
        odo.append(d * np.array([1.0, 1.0, 0.95]))
    g = PoseGraph()
    g.add_node(truth[0])
    est = truth[0]
    for k, d in enumerate(odo):
        est = compose(est, d)
        g.add_node(est)
        g.add_between(k, k + 1, d, (0.05, 0.05, 0.05))
    before = np.linalg.norm(g.pose(16)[:2] - truth[16][:2])
    # The robot recognises the start: node 16 is node 0. One wrong closure too (outlier).
    g.add_loop_closure(0, 16, (0.0, 0.0, 0.0), (0.01, 0.01, 0.01))
    g.add_loop_closure(4, 12, (2.0, 2.0, 1.0), (0.01, 0.01, 0.01))
    g.optimize()
    after = np.linalg.norm(g.pose(16)[:2] - truth[16][:2])
    assert before > 0.5
    assert after < 0.1 * before
    assert g.edges("loop") == [(0, 16), (4, 12)]


def test_pose_graph_bad_input():
    g = PoseGraph()
    g.add_node((0.0, 0.0, 0.0))
    with pytest.raises(PoseGraphError, match="no node 3"):
        g.add_between(0, 3, (1.0, 0.0, 0.0), (0.1, 0.1, 0.1))
    with pytest.raises(PoseGraphError, match="non-finite"):
        g.add_node((np.nan, 0.0, 0.0))
    g.add_node((1.0, 0.0, 0.0))
    with pytest.raises(PoseGraphError, match="sigmas must be positive"):
        g.add_between(0, 1, (1.0, 0.0, 0.0), (0.1, 0.0, 0.1))


def test_slam_corrects_a_drifting_loop():
    world = room()
    truth = _square_loop()
    odom = _drifting_odometry(truth)
    slam = PoseGraphSlam(truth[0])
    est = []
    for k in range(len(truth)):
        scan = scan_at(world, truth[k], noise=0.01, seed=k) if k % 2 == 0 else None
        est.append(slam.update(odom[k], scan))
    est = np.array(est)
    assert slam.loop_closures, slam.stats
    assert slam.map_revision == len(slam.loop_closures)
    dr_ate, slam_ate = _ate(odom, truth), _ate(est, truth)
    assert dr_ate > 0.5
    assert slam_ate < 0.1 and slam_ate < dr_ate / 5
    # The last keyframe's optimised pose is where the robot truly was then.
    last = slam.keyframes[-1]
    k_last = int(np.argmin(np.linalg.norm(odom[:, :2] - last.odometry_pose[:2], axis=1)))
    assert np.linalg.norm(slam.keyframe_poses()[-1, :2] - truth[k_last, :2]) < 0.05
    assert np.linalg.norm(est[-1, :2] - truth[-1, :2]) < 0.05


def test_slam_without_scans_is_odometry_and_rejects_bad_pose():
    slam = PoseGraphSlam((1.0, 2.0, 0.0))
    assert np.allclose(slam.update((0.0, 0.0, 0.0), None), (1.0, 2.0, 0.0))
    with pytest.raises(ValueError, match="odometry pose"):
        slam.update((np.nan, 0.0, 0.0), None)


def test_slam_relocalise_takes_out_the_drift_against_earlier_keyframes():
    from dataclasses import replace

    world = room()
    truth = _square_loop()
    odom = _drifting_odometry(truth)
    # No loop closures on the way: the pose carries the drift of the scan-matching chain.
    slam = PoseGraphSlam(truth[0])
    slam.config = replace(slam.config, loop_search_radius=0.0)
    for k in range(len(truth)):
        slam.update(odom[k], scan_at(world, truth[k], noise=0.01, seed=k) if k % 2 == 0 else None)
    assert not slam.loop_closures
    before = float(np.linalg.norm(slam.pose[:2] - truth[-1, :2]))
    slam.config = replace(slam.config, loop_search_radius=1.5)
    revision = slam.map_revision
    accepted = slam.relocalise(odom[-1], scan_at(world, truth[-1], noise=0.01, seed=7))
    after = float(np.linalg.norm(slam.pose[:2] - truth[-1, :2]))
    assert accepted >= 1 and slam.map_revision == revision + 1
    assert after < 0.02 and after < before / 2, (before, after)
    # Nothing near to match against (the robot far from every keyframe): the pose stands.
    far = PoseGraphSlam(truth[0])
    far.update(odom[0], scan_at(world, truth[0]))
    assert far.relocalise(odom[0], scan_at(world, truth[0])) == 0
    with pytest.raises(ValueError, match="odometry pose"):
        slam.relocalise((np.nan, 0.0, 0.0), scan_at(world, truth[-1]))


def test_slam_relocalise_on_first_entry_matches_the_submap_of_keyframes_farther_away():
    # Drive east along the south side, then north into the east corridor with the scan
    # matcher off (odometry only: the drift of a first entry), and re-localise there. No
    # keyframe old enough lies within ``loop_search_radius`` (1.5 m), but the oldest
    # keyframes 2-3 m away saw the same walls.
    from dataclasses import replace

    world = room()
    step = 0.05
    east = [[x, 1.3, 0.0] for x in np.arange(1.0, 5.0, step)]
    north = [[5.0, y, math.pi / 2] for y in np.arange(1.3, 3.3, step)]
    truth = np.array(east + north)
    rng = np.random.default_rng(5)
    odom = [truth[0].copy()]  # 2 % too far, a slight yaw bias: centimetres over 2 m
    for k in range(1, len(truth)):
        d = relative(truth[k - 1], truth[k]) * np.array([1.02, 1.0, 1.0])
        odom.append(compose(odom[-1], d + np.array([0.0, 0.0, 3e-4]) + rng.normal(0, 3e-4, 3)))
    odom = np.array(odom)
    slam = PoseGraphSlam(truth[0])
    slam.config = replace(slam.config, loop_search_radius=0.0)
    blind = replace(slam.config, min_fitness=1.01, unconverged_min_fitness=1.01,
                    track_scans=False)
    for k in range(len(truth)):
        if k == len(east):
            slam.config = blind
        slam.update(odom[k], scan_at(world, truth[k], noise=0.01, seed=k) if k % 2 == 0 else None)
    assert not slam.loop_closures
    here = truth[-1]
    poses = slam.keyframe_poses()
    old = poses[: len(poses) - slam.config.loop_min_separation + 1]
    assert np.hypot(*(old[:, :2] - here[:2]).T).min() > 1.5  # the old search finds nothing
    before = float(np.linalg.norm(slam.pose[:2] - here[:2]))
    slam.config = replace(slam.config, loop_search_radius=1.5, min_fitness=0.7,
                          unconverged_min_fitness=0.9)
    scan = scan_at(world, here, noise=0.01, seed=99)
    # Without the submap (the keyframes within 1.5 m only) nothing matches: the drift stands.
    import copy

    near_only = copy.deepcopy(slam)
    near_only.config = replace(slam.config, relocalise_keyframes=0)
    assert near_only.relocalise(odom[-1], scan) == 0
    assert np.linalg.norm(near_only.pose[:2] - here[:2]) > 0.02
    accepted = slam.relocalise(odom[-1], scan)
    after = float(np.linalg.norm(slam.pose[:2] - here[:2]))
    assert before > 0.03, before
    assert accepted == 1 and after < 0.01, (before, after, slam.stats)


def test_full_covariance_edge_is_loose_in_the_parent_frame_direction_only():
    # Node 1 is 1 m ahead of node 0 and turned by 90 deg. A scan edge is sure of y and
    # theta but knows nothing of x (in node 0's frame: a corridor along x); a looser
    # odometry edge disagrees in both x and y. The optimum follows the odometry in x
    # and the scan in y; gtsam's tangent frame is node 1's (turned), so a covariance
    # not rotated into it would swap the roles.
    g = PoseGraph()
    g.add_node((0.0, 0.0, 0.0))
    g.add_node((1.0, 0.0, math.pi / 2))
    g.add_between(0, 1, (1.3, 0.1, math.pi / 2), (0.05, 0.05, 0.05), "odometry")
    g.add_between(0, 1, (1.0, 0.0, math.pi / 2), None, "scan",
                  covariance=np.diag([1.0, 1e-4, 1e-4]))
    g.optimize()
    x, y, th = g.pose(1)
    assert x == pytest.approx(1.3, abs=0.01)
    assert y == pytest.approx(0.0, abs=0.01)
    assert th == pytest.approx(math.pi / 2, abs=0.01)
    with pytest.raises(PoseGraphError, match="positive definite"):
        g.add_between(0, 1, (1.0, 0.0, 0.0), None, covariance=np.diag([1.0, 0.0, 1.0]))
    with pytest.raises(PoseGraphError, match="3 x 3"):
        g.add_loop_closure(0, 1, (1.0, 0.0, 0.0), None, covariance=np.eye(2))
    with pytest.raises(PoseGraphError, match="sigmas or a covariance"):
        g.add_between(0, 1, (1.0, 0.0, 0.0), None)


@pytest.mark.parametrize(("odometry_sigmas", "dragged"), [((0.3, 0.3), False),
                                                           ((0.03, 0.03), True)])
def test_biased_odometry_does_not_drag_the_scan_matched_chain(odometry_sigmas, dragged):
    # 80 steps of the loop with wheels that turn 0.004 rad per step too far (a steady
    # bias, not noise), no loop closure on the way: the keyframes follow the scan matches.
    # The first loop closure optimises the whole graph; with odometry sigmas that cover its
    # bias (the default) the chain stays where ICP put it, with sigmas a tenth of that the
    # biased odometry edges bend it by 3 cm (by 14 cm, and by 3 cm at a third of the
    # default, before an odometry edge was loosened by its disagreement with the scan
    # match).
    from dataclasses import replace

    world = room()
    truth = _square_loop()[:80]
    odom = _drifting_odometry(truth)
    slam = PoseGraphSlam(truth[0])
    slam.config = replace(slam.config, loop_search_radius=0.0,
                          odometry_sigma_per_m=odometry_sigmas[0],
                          odometry_sigma_per_rad=odometry_sigmas[1])
    for k in range(len(truth)):
        slam.update(odom[k], scan_at(world, truth[k], noise=0.01, seed=k) if k % 2 == 0 else None)
    assert not slam.loop_closures and slam.stats["scan_rejected"] <= 1
    before = float(np.linalg.norm(slam.pose[:2] - truth[-1, :2]))
    slam.graph.optimize()  # what a loop closure does
    after = float(np.linalg.norm(slam.pose[:2] - truth[-1, :2]))
    assert before < 0.02
    if dragged:
        assert after > before + 0.01, (before, after)
    else:
        assert after < before + 0.005, (before, after)


def test_relocalising_through_a_door_does_not_pair_a_thin_walls_two_faces():
    # Drive from the south half of a room through the door of a 5 cm wall into the north
    # half and re-localise there: the submap of the oldest keyframes near by sees the
    # wall's south face, the scan its north face. Paired with each other they pulled the
    # pose 1.4 cm off (the map of a whole room moved with it in mission I); with the
    # facing test the re-localisation takes the drift out instead.
    import dataclasses

    from taskprio.navigation.slam import SlamConfig
    from tests.navigation.test_scan_matching import _thin_wall

    w = _thin_wall()
    corners = np.array([[1.0, 1.5], [3.0, 1.5], [3.0, 4.5], [4.5, 4.5]])
    truth = []
    for a, b in itertools.pairwise(corners):
        th = math.atan2(b[1] - a[1], b[0] - a[0])
        n = int(np.hypot(*(b - a)) / 0.05)
        truth += [[*(a + (b - a) * t), th] for t in np.linspace(0, 1, n, endpoint=False)]
    truth = np.array(truth)
    odom = _drifting_odometry(truth)
    errors = {}
    for facing in (False, True):
        slam = PoseGraphSlam(truth[0], dataclasses.replace(SlamConfig(), facing_surfaces=facing))
        for k, (t, o) in enumerate(zip(truth, odom, strict=True)):
            slam.update(o, scan_at(w, t, noise=0.003, seed=k) if k % 2 == 0 else None)
        assert slam.relocalise(odom[-1], scan_at(w, truth[-1], noise=0.003, seed=999)) >= 1
        errors[facing] = float(np.linalg.norm(slam.pose[:2] - truth[-1][:2]))
    assert errors[False] > 0.01  # the pull across the wall this guards against
    assert errors[True] < 0.005, errors


@pytest.mark.parametrize(("ground", "seconds", "turn_rate"), [
    # Before (matches guessed from the odometry since the keyframe): 69, 168, 172 and
    # 177 deg off; a keyframe's good match was rejected as a jump beyond max_correction
    # and every later match followed the mis-posed keyframe.
    (0.5, 3.0, 1.5),
    (0.3, 6.0, 1.5),
    (0.0, 3.0, 3.0),  # wheels spinning on the spot: each scan's guess 0.6 rad off
    (0.2, 6.0, 2.0),  # 0.32 rad off per scan: the retry from the slipped guesses finds it
])
def test_a_spin_whose_wheels_slip_keeps_the_heading(ground, seconds, turn_rate):
    # The robot spins in place in a 3 m x 3 m room (the same under quarter turns) with
    # its wheels, and so the odometry, turning at turn_rate (rad/s); for `seconds` the
    # ground turns only `ground` of that. Scans at 5 Hz with 1 cm noise.
    world = square_room(3.0)
    truth = np.array([0.6, 0.6, 0.0])
    odom = truth.copy()
    slam = PoseGraphSlam(truth)
    dt, errors = 0.2, []
    for k in range(round((seconds + 5.0) / dt)):
        est = slam.update(odom, scan_at(world, truth, noise=0.01, seed=k))
        errors.append(math.remainder(est[2] - truth[2], 2 * math.pi))
        slipping = 1.0 <= k * dt < 1.0 + seconds
        truth = truth + [0.0, 0.0, (ground if slipping else 1.0) * turn_rate * dt]
        odom = odom + [0.0, 0.0, turn_rate * dt]
    assert truth[2] > 2 * math.pi  # more than a whole turn
    assert max(abs(e) for e in errors) < math.radians(1.0), math.degrees(max(errors, key=abs))
    assert np.hypot(*(slam.pose[:2] - truth[:2])) < 0.02
    assert not slam.lost


@pytest.mark.parametrize("garbled", [False, True])
def test_slam_is_lost_once_no_scan_matches_over_a_long_drive(garbled):
    # Drive the loop's first side (3.75 m); with `garbled`, after 1 m the lidar's ranges
    # come in a random order (a faulty driver): no later scan matches the map, and once
    # the wheels drove lost_distance (1 m) so, SLAM says it is lost.
    import dataclasses

    world = room()
    truth = _square_loop()[:75]
    rng = np.random.default_rng(2)
    lost_at = None
    slam = PoseGraphSlam(truth[0])
    for k, pose in enumerate(truth):
        scan = scan_at(world, pose, noise=0.01, seed=k)
        if garbled and k >= 20:
            scan = dataclasses.replace(scan, ranges=rng.permutation(scan.ranges))
        slam.update(pose, scan)
        if slam.lost and lost_at is None:
            lost_at, reason = k, slam.lost
    if not garbled:
        assert lost_at is None and slam.stats["max_unmatched_m"] < 0.2
        return
    assert lost_at is not None and 37 <= lost_at <= 41, lost_at  # 1 m after the last match
    assert reason.startswith("SLAM lost: no scan matched the map over the last 1.0 m and 0 deg")
    assert "the scans agree neither with the map nor with the wheel odometry" in reason


@pytest.mark.parametrize("garbled", [False, True])
def test_a_base_jittering_on_the_spot_is_not_lost(garbled):
    # The whole-robot motion of a pick can rock the base back and forth by a few cm and
    # degrees for many seconds: no keyframe, no tracked scan (it never leaves the tracking
    # step), while the odometry path adds up past lost_distance and lost_angle. Mission I
    # failed "SLAM lost" so with the pose 2 mm off. A garbled lidar on the same jitter
    # stays unnoticed too (nothing moved far enough to need a match), but once the base
    # then drives off, it is lost as before.
    import dataclasses

    world = room()
    start = np.array([1.2, 1.4, 0.3])
    slam = PoseGraphSlam(start)
    rng = np.random.default_rng(4)
    for k in range(400):  # 80 s at 5 Hz, 4 cm / 0.08 rad swings
        phase = math.sin(0.9 * k)
        pose = start + [0.04 * phase * math.cos(0.3), 0.04 * phase * math.sin(0.3),
                        0.08 * math.sin(1.3 * k)]
        scan = scan_at(world, pose, noise=0.01, seed=k)
        if garbled:
            scan = dataclasses.replace(scan, ranges=rng.permutation(scan.ranges))
        slam.update(pose, scan)
        assert not slam.lost, (k, slam.lost)
    assert len(slam.keyframes) == 1
    assert np.hypot(*(slam.pose[:2] - pose[:2])) < 0.01
    if not garbled:
        return
    for k in range(1, 50):  # drive off along the heading, 2.5 cm per scan
        pose = start + [0.025 * k * math.cos(0.3), 0.025 * k * math.sin(0.3), 0.0]
        slam.update(pose, dataclasses.replace(scan_at(world, pose, seed=k),
                                              ranges=rng.permutation(scan.ranges)))
    assert slam.lost.startswith("SLAM lost: no scan matched the map over the last 1.")
