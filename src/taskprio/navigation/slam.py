"""Pose-graph SLAM from wheel odometry and lidar scans.

:class:`PoseGraphSlam` keeps *keyframes*: a scan and a pose-graph node every
``keyframe_distance`` metres or ``keyframe_angle`` radians travelled (by odometry). Each new
keyframe gets

* an odometry edge from the previous keyframe (sigmas growing with the distance driven,
  and by how far the scan match disagrees with the odometry: slipping wheels),
* a scan-matching edge when ICP of its scan against the last few keyframes (a local submap)
  is acceptable (converged, enough inliers, small error, close to the guess),
* loop-closure candidates: older keyframes (at least ``loop_min_separation`` keyframes back)
  within ``loop_search_radius`` in the current estimate; the nearest few are matched by
  ICP and the first acceptable match becomes a Huber-robust loop-closure edge, after which
  the whole graph is optimised and :attr:`PoseGraphSlam.map_revision` goes up (a grid built
  from the keyframes should then be rebuilt).

Between keyframes every scan is matched against the local submap too (*tracking*). The guess
of each match, a tracked scan's or a keyframe's, is the last tracked pose composed with the
odometry since it, so a wheel slip sits in it only since the last tracked scan; where that
match fails and the odometry moved far since, it is tried again from half and from none of
that motion (slipping wheels turn more than the ground moves). The current pose is the last
tracked pose (or keyframe estimate) composed with the odometry since it. When no scan
matched while the odometry drove ``lost_distance`` or turned ``lost_angle``,
:attr:`PoseGraphSlam.lost` says why: the pose is dead reckoning then.

:meth:`PoseGraphSlam.relocalise` re-localises on demand (e.g. before a precise manoeuvre
at a known map point): the scan becomes a keyframe matched against every older keyframe
near it and against a submap merged from the oldest keyframes within a wider radius (the
map of earlier visits, which also covers a place entered for the first time), each
acceptable match a loop-closure edge, and the graph is optimised, so that the drift
gathered since those visits is taken out now rather than at the next loop-closure search.

Frames: the map frame is the frame of ``initial_pose`` (the world NED frame in simulation,
so SLAM, dead reckoning and ground truth compare directly); odometry poses come from any
frame that moves with the odometry (e.g. :class:`~taskprio.navigation.DeadReckoning`). Poses
are ``(x, y, theta)`` in m, m, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from taskprio.interface import LaserScan
from taskprio.navigation.pose_graph import PoseGraph
from taskprio.navigation.scan_matching import (
    ScanMatch,
    ScanMatchError,
    compose,
    invert,
    match_scans,
    relative,
    scan_points,
    surface_normals,
    transform_points,
)
from taskprio.robots.params import TURTLEBOT
from taskprio.validation import check_vector

__all__ = ["Keyframe", "PoseGraphSlam", "SlamConfig"]


@dataclass(frozen=True)
class SlamConfig:
    """Tuning of :class:`PoseGraphSlam` (m, rad)."""

    #: A new keyframe after this distance or this rotation (odometry), m / rad.
    keyframe_distance: float = 0.3
    keyframe_angle: float = 0.35
    #: Pose of the lidar in the base frame ``(x, y, theta)``.
    sensor_pose: tuple[float, float, float] = (TURTLEBOT.lidar_x, 0.0, 0.0)
    #: Returns beyond this range are not used for matching, m.
    max_range: float = 8.0
    #: Odometry edge sigmas: constant part and part per metre (x, y) / per metre and
    #: radian turned (theta). Wheel odometry errs by a steady bias (wheel radius and track
    #: mismatch), not by zero-mean noise, so its sigmas must cover the bias: at a third of
    #: these the first loop closure's optimisation let the biased odometry edges of a
    #: whole first visit bend the scan-matched chain (rooms layout: the east room 2 cm
    #: and 0.006 rad off, marker 5 placed 1.2-2.0 cm off; with these 0.6-0.8 cm).
    odometry_sigma_base: tuple[float, float, float] = (0.01, 0.01, 0.005)
    odometry_sigma_per_m: float = 0.3
    odometry_sigma_per_rad: float = 0.3
    #: Scan-matching and loop-closure edge sigmas.
    scan_sigmas: tuple[float, float, float] = (0.01, 0.01, 0.005)
    loop_sigmas: tuple[float, float, float] = (0.02, 0.02, 0.01)
    #: Shape scan-matching and loop-closure edges by how well each match is constrained
    #: (:meth:`~taskprio.navigation.scan_matching.ScanMatch.covariance`: the sigmas above
    #: in the best-constrained direction, looser along a corridor); ``False``: the
    #: diagonal sigmas for every match.
    information_weighting: bool = True
    #: Largest standard deviation an information-weighted edge gets in a direction the
    #: match does not constrain, m / rad.
    information_max_sigma: float = 0.5
    #: Loop closures and re-localisation matches whose weakest translation direction has
    #: less than this fraction of the strongest one's information are not used (a bare
    #: corridor or a single wall: the match slides along it).
    loop_min_degeneracy: float = 0.0
    #: Keyframes matched against as the local submap of a new keyframe.
    submap_keyframes: int = 6
    #: Wheels that slip turn more than the ground moves: when the local match from the
    #: odometry guess fails, it is tried again from guesses that take these fractions of
    #: the odometry motion since the last scan-tracked pose (only where that motion is more
    #: than half the ``max_correction`` gates, so that a slip could have put the guess
    #: beyond them). ``()``: no retries.
    slip_fractions: tuple[float, ...] = (0.5, 0.0)
    #: SLAM is lost (:attr:`PoseGraphSlam.lost`) once the odometry drove this far (m) or
    #: turned this much (rad) with no scan matching the local submap (neither a tracked
    #: scan nor a keyframe): the pose is then dead reckoning. In the shipped mission I
    #: layouts the most between two matches was 0.18 m and 0.31 rad.
    lost_distance: float = 1.0
    lost_angle: float = math.pi
    #: ICP acceptance: inlier fraction, inlier RMSE (m), largest jump from the guess.
    min_fitness: float = 0.7
    max_rmse: float = 0.04
    max_correction: tuple[float, float] = (0.3, 0.3)
    #: Scan matcher (see :func:`~taskprio.navigation.scan_matching.match_scans`): in the
    #: mission runs point-to-line ICP kept the SLAM pose within 1 cm where GICP drifted by
    #: 0.2-0.5 deg per match where the view opened up (e.g. at a corridor's mouth).
    scan_method: str = "point_to_line"
    #: Pair a scan point only with submap points whose surface faces the same way (seen
    #: from the same side; see ``match_scans``' normals, each keyframe's computed on its
    #: own scan; ``False``: normals of the merged submap, no facing test): a
    #: re-localisation against
    #: keyframes on the far side of a 5 cm wall paired its two faces and moved the map of a
    #: room 0.7 cm (sweep layout I-3 of seed 9: SLAM 1.8 cm off at a place).
    facing_surfaces: bool = True
    #: A match that did not meet the solver's convergence test is still used with at least
    #: this inlier fraction.
    unconverged_min_fitness: float = 0.9
    #: Loop closure search: radius in the estimate (m), keyframes to skip back, candidates.
    loop_search_radius: float = 1.5
    loop_min_separation: int = 10
    loop_max_candidates: int = 3
    loop_min_fitness: float = 0.8
    #: Try the oldest candidates in the radius first (they carry the least drift), not the
    #: nearest.
    loop_oldest_first: bool = True
    #: Keyframes between two loop-closure searches (each closure re-optimises the graph).
    loop_interval: int = 5
    #: Match every scan that makes no keyframe against the local submap too, so that the
    #: pose between keyframes carries no odometry drift (biased wheels drift by degrees
    #: per metre).
    track_scans: bool = True
    #: ... once the odometry moved this far (m) or turned this much (rad) since the last
    #: tracked scan (between two, the odometry's drift is well below a millimetre).
    track_distance: float = 0.1
    track_angle: float = 0.1
    #: :meth:`PoseGraphSlam.relocalise` also matches the scan against one submap merged
    #: from the oldest keyframes (at least ``loop_min_separation`` back) within this
    #: radius, m: a place entered for the first time is still seen by keyframes a few
    #: metres away (in the default mission the nearest old keyframes were 3.2 m and 1.7 m
    #: from the places of markers 2 and 3, so nothing within ``loop_search_radius`` was
    #: matched and marker 3 went down 3.2 cm off).
    relocalise_radius: float = 4.0
    #: Keyframes in that submap (the oldest first: they carry the least drift).
    relocalise_keyframes: int = 12
    #: Inlier fraction the submap match needs (the view differs from the keyframes').
    relocalise_min_fitness: float = 0.7
    #: Largest correction (m, rad) a submap match may make: re-localising takes out
    #: centimetres of drift, a larger jump is a wrong match.
    relocalise_max_correction: tuple[float, float] = (0.15, 0.1)


@dataclass(frozen=True)
class Keyframe:
    """One keyframe: its scan, its points in the base frame, its odometry pose and its
    points' surface normals (base frame, facing the lidar; see
    :func:`~taskprio.navigation.scan_matching.surface_normals`)."""

    index: int
    scan: LaserScan
    points: np.ndarray
    odometry_pose: np.ndarray
    normals: np.ndarray


class PoseGraphSlam:
    """Keyframe pose-graph SLAM (see the module docstring).

    Args:
        initial_pose: the robot's pose in the map frame at the first update.
        config: tuning.
    """

    def __init__(
        self,
        initial_pose: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 0.0),
        config: SlamConfig | None = None,
    ) -> None:
        self.config = config or SlamConfig()
        self._initial = check_vector("initial_pose", initial_pose, 3, ("x", "y", "theta"))
        self.graph = PoseGraph()
        self.keyframes: list[Keyframe] = []
        self._odom: np.ndarray | None = None
        #: Latest scan-tracked pose between keyframes: ``(odometry pose then, pose
        #: relative to the last keyframe)``.
        self._track: tuple[np.ndarray, np.ndarray] | None = None
        #: Goes up whenever keyframe poses move (a loop closure was optimised).
        self.map_revision = 0
        #: ``(i, j)`` of every accepted loop closure.
        self.loop_closures: list[tuple[int, int]] = []
        #: Counts of scan-matching outcomes, for reports.
        self.stats = {"scan_edges": 0, "scan_rejected": 0, "max_rejected_in_row": 0,
                      "slip_matches": 0, "loop_tried": 0, "loop_rejected": 0,
                      "max_unmatched_m": 0.0, "max_unmatched_rad": 0.0}
        #: Keyframes since the last one whose scan matched the local submap.
        self.rejected_in_row = 0
        #: Odometry path (m, rad) since a scan last matched the local submap (no more
        #: than the net motion while the base is within the tracking step of that pose).
        self.unmatched = np.zeros(2)
        self._matched_odom = np.zeros(3)  # odometry pose of the last match

    # ------------------------------------------------------------------ state
    @property
    def initialised(self) -> bool:
        """Whether the first keyframe exists."""
        return bool(self.keyframes)

    @property
    def lost(self) -> str:
        """``""`` or, once the odometry moved ``lost_distance`` or turned ``lost_angle``
        with no scan matching the local submap, why SLAM is lost."""
        cfg, (dist, turn) = self.config, self.unmatched
        if dist < cfg.lost_distance and turn < cfg.lost_angle:
            return ""
        return (f"SLAM lost: no scan matched the map over the last {dist:.1f} m and "
                f"{math.degrees(turn):.0f} deg of wheel odometry ({self.rejected_in_row} "
                f"keyframes in a row): the scans agree neither with the map nor with the "
                f"wheel odometry (wheels slipping beyond recovery, or a faulty lidar)")

    @property
    def pose(self) -> np.ndarray:
        """Current SLAM pose in the map frame ``(x, y, theta)``."""
        if not self.keyframes or self._odom is None:
            return self._initial.copy()
        last = self.keyframes[-1]
        if self._track is not None:
            odom_then, rel = self._track
            return compose(compose(self.graph.pose(last.index), rel),
                           relative(odom_then, self._odom))
        return compose(self.graph.pose(last.index), relative(last.odometry_pose, self._odom))

    def keyframe_poses(self) -> np.ndarray:
        """Optimised poses of every keyframe, ``n x 3``."""
        return self.graph.poses()

    def map_T_odom(self) -> np.ndarray:
        """Pose of the odometry frame in the map frame (the correction SLAM applies)."""
        if not self.keyframes:
            return np.zeros(3)
        last = self.keyframes[-1]
        return compose(self.graph.pose(last.index), invert(last.odometry_pose))

    # ------------------------------------------------------------------ update
    def update(self, odometry_pose: object, scan: LaserScan | None) -> np.ndarray:
        """Feed the odometry pose now and the latest scan (``None``: none new).

        A keyframe is added when the robot moved far enough since the last one (and a scan
        with enough valid returns is given). Returns the current SLAM pose.

        Raises:
            ValueError: if ``odometry_pose`` is not three finite numbers.
        """
        odom = check_vector("odometry pose", odometry_pose, 3, ("x", "y", "theta"))
        self._odometry_moved(odom)
        if scan is None:
            return self.pose
        if self.keyframes:
            moved = relative(self.keyframes[-1].odometry_pose, odom)
            cfg = self.config
            if (math.hypot(moved[0], moved[1]) < cfg.keyframe_distance
                    and abs(moved[2]) < cfg.keyframe_angle):
                if cfg.track_scans:
                    self._track_scan(scan, odom)
                return self.pose
        try:
            points = scan_points(
                scan, self.config.sensor_pose, self.config.max_range, min_points=20
            )
        except ScanMatchError:
            return self.pose  # a scan with too few returns makes no keyframe
        self._add_keyframe(scan, points, odom)
        return self.pose

    def _odometry_moved(self, odom: np.ndarray) -> None:
        """Store the odometry pose ``odom`` and add its step to :attr:`unmatched`."""
        if self._odom is not None and self.keyframes:
            step = relative(self._odom, odom)
            self.unmatched += (math.hypot(step[0], step[1]), abs(step[2]))
            # Within the tracking step of the last matched pose the base has not gone
            # anywhere unmatched: a base that jitters on the spot (the whole-robot motion
            # of a pick) adds up path, not error.
            net = relative(self._matched_odom, odom)
            dist, turn = math.hypot(net[0], net[1]), abs(net[2])
            if dist < self.config.track_distance and turn < self.config.track_angle:
                self.unmatched = np.minimum(self.unmatched, (dist, turn))
            self.stats["max_unmatched_m"] = max(self.stats["max_unmatched_m"],
                                                round(float(self.unmatched[0]), 3))
            self.stats["max_unmatched_rad"] = max(self.stats["max_unmatched_rad"],
                                                  round(float(self.unmatched[1]), 3))
        self._odom = odom

    def _matched(self, odom: np.ndarray) -> None:
        """A scan matched the map at the odometry pose ``odom``: nothing is unmatched."""
        self.unmatched[:] = 0.0
        self._matched_odom = odom.copy()

    def _track_scan(self, scan: LaserScan, odom: np.ndarray) -> None:
        """Pose between keyframes by matching ``scan`` against the local submap."""
        cfg = self.config
        try:
            points = scan_points(scan, cfg.sensor_pose, cfg.max_range, min_points=20)
        except ScanMatchError:
            return
        since = relative(self._track[0] if self._track is not None
                         else self.keyframes[-1].odometry_pose, odom)
        if math.hypot(since[0], since[1]) < cfg.track_distance and abs(
                since[2]) < cfg.track_angle:
            return  # barely moved (or standing still while the arm works): odometry holds
        last = self.keyframes[-1]
        ref = self.graph.pose(last.index)
        submap = self._submap(self.keyframes[-cfg.submap_keyframes:], ref)
        match, _ = self._match_local(submap, points, odom)
        if match is not None:
            self._track = (odom.copy(), np.asarray(match.transform, dtype=float))
            self._matched(odom)

    def _since_track(self, odom: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(last scan-tracked pose relative to the last keyframe's estimate, odometry
        motion since it)``; without a tracked pose since the keyframe ``(0, odometry since
        it)``. Composed, they are the guess of a local match: a slip of the wheels sits in
        it only since the last tracked scan, not since the keyframe."""
        if self._track is not None:
            odom_then, rel = self._track
            return rel, relative(odom_then, odom)
        return np.zeros(3), relative(self.keyframes[-1].odometry_pose, odom)

    def _match_local(self, target: tuple[np.ndarray, np.ndarray], points: np.ndarray,
                     odom: np.ndarray) -> tuple[ScanMatch | None, np.ndarray]:
        """Match ``points`` (the scan at odometry pose ``odom``) against the local submap
        ``target`` (in the last keyframe's frame) from the guess of :meth:`_since_track`;
        if that fails, from the guesses of ``slip_fractions``. Returns ``(match or None,
        the guess)``."""
        cfg = self.config
        base, increment = self._since_track(odom)
        guess = compose(base, increment)
        match = self._match(target, points, guess, cfg.min_fitness)
        if match is None and (
                math.hypot(increment[0], increment[1]) > 0.5 * cfg.max_correction[0]
                or abs(increment[2]) > 0.5 * cfg.max_correction[1]):
            for fraction in cfg.slip_fractions:
                match = self._match(target, points, compose(base, fraction * increment),
                                    cfg.min_fitness)
                if match is not None:
                    self.stats["slip_matches"] += 1
                    break
        return match, guess

    def _add_keyframe(self, scan: LaserScan, points: np.ndarray, odom: np.ndarray,
                      close_loops: bool = True) -> None:
        cfg = self.config
        if not self.keyframes:
            self._track = None
            self._matched(odom)
            idx = self.graph.add_node(self._initial)
            self.keyframes.append(Keyframe(idx, scan, points, odom.copy(),
                                           self._normals(points)))
            return
        prev = self.keyframes[-1]
        odo_delta = relative(prev.odometry_pose, odom)
        prev_est = self.graph.pose(prev.index)
        dist, ang = math.hypot(odo_delta[0], odo_delta[1]), abs(odo_delta[2])
        grow = dist * cfg.odometry_sigma_per_m
        turn = (dist + ang) * cfg.odometry_sigma_per_rad
        sig = np.asarray(cfg.odometry_sigma_base) + np.array([grow, grow, turn])

        # Scan matching against the local submap, in the previous keyframe's frame.
        submap = self._submap(self.keyframes[-cfg.submap_keyframes:], prev_est)
        match, guess = self._match_local(submap, points, odom)
        self._track = None
        idx = self.graph.add_node(compose(prev_est, guess))
        # The odometry edge. Where the scans disagree with the wheel odometry (the wheels
        # slipped), it is looser by the disagreement, so that an optimisation does not pull
        # the scan-matched chain back toward the slip; without a match, it carries the
        # guess (the scan-tracked pose plus the odometry since), not the raw odometry.
        measured = odo_delta if match is not None else guess
        seen = match.transform if match is not None else guess
        slip = np.abs(relative(odo_delta, seen))
        self.graph.add_between(prev.index, idx, measured, sig + slip, "odometry")
        if match is not None:
            self._add_match(prev.index, idx, match, "scan")
            self.graph.set_pose(idx, compose(prev_est, match.transform))
            self.stats["scan_edges"] += 1
            self.rejected_in_row = 0
            self._matched(odom)
        else:
            self.stats["scan_rejected"] += 1
            self.rejected_in_row += 1
            self.stats["max_rejected_in_row"] = max(self.stats["max_rejected_in_row"],
                                                    self.rejected_in_row)
        self.keyframes.append(Keyframe(idx, scan, points, odom.copy(), self._normals(points)))
        if close_loops:
            self._close_loops(idx, points)

    def relocalise(self, odometry_pose: object, scan: LaserScan,
                   max_matches: int = 4) -> int:
        """Re-localise against the map of earlier visits (see the module docstring): the
        scan becomes a keyframe; older keyframes (at least ``loop_min_separation`` back)
        within ``loop_search_radius`` are matched, oldest first, until ``max_matches``
        were accepted; then the scan is matched against one submap of the oldest keyframes
        within ``relocalise_radius`` (a place entered for the first time is still seen by
        keyframes farther away). Each accepted match is a loop-closure edge and the graph
        is optimised. Returns the number of accepted matches (0: nothing near to match
        against, or no match good enough; the pose is then unchanged).

        Raises:
            ValueError: if ``odometry_pose`` is not three finite numbers.
        """
        odom = check_vector("odometry pose", odometry_pose, 3, ("x", "y", "theta"))
        self._odometry_moved(odom)
        cfg = self.config
        try:
            points = scan_points(scan, cfg.sensor_pose, cfg.max_range, min_points=20)
        except ScanMatchError:
            return 0
        if not self.keyframes:
            self._add_keyframe(scan, points, odom)
            return 0
        self._add_keyframe(scan, points, odom, close_loops=False)
        idx = self.keyframes[-1].index
        poses = self.graph.poses()
        here = poses[idx]
        older = poses[: max(idx - cfg.loop_min_separation + 1, 0)]
        dist = np.hypot(older[:, 0] - here[0], older[:, 1] - here[1])
        accepted = 0
        for k in (int(k) for k in np.flatnonzero(dist <= cfg.loop_search_radius)):
            self.stats["loop_tried"] += 1
            nbrs = [f for f in self.keyframes[max(k - 1, 0): k + 2] if f.index < idx]
            match = self._match(self._submap(nbrs, poses[k]), points,
                                relative(poses[k], here), cfg.loop_min_fitness, loop=True)
            if match is None:
                self.stats["loop_rejected"] += 1
                continue
            self._add_match(k, idx, match, "loop")
            accepted += 1
            if accepted >= max_matches:
                break
        if self._relocalise_on_submap(idx, points, poses):
            accepted += 1
        if accepted:
            self.graph.optimize()
            self.map_revision += 1
        return accepted

    def _relocalise_on_submap(self, idx: int, points: np.ndarray, poses: np.ndarray) -> bool:
        """Match keyframe ``idx``'s ``points`` against one submap of the oldest keyframes
        within ``relocalise_radius`` (in the frame of the nearest of them); an acceptable
        match becomes a loop-closure edge. Returns whether one was added."""
        cfg = self.config
        here = poses[idx]
        older = poses[: max(idx - cfg.loop_min_separation + 1, 0)]
        if not len(older) or cfg.relocalise_keyframes <= 0:
            return False
        dist = np.hypot(older[:, 0] - here[0], older[:, 1] - here[1])
        near = np.flatnonzero(dist <= cfg.relocalise_radius)[: cfg.relocalise_keyframes]
        if not len(near):
            return False
        anchor = int(near[np.argmin(dist[near])])
        self.stats["loop_tried"] += 1
        target = self._submap([self.keyframes[int(k)] for k in near], poses[anchor])
        guess = relative(poses[anchor], here)
        match = self._match(target, points, guess, cfg.relocalise_min_fitness, loop=True)
        jump = relative(guess, match.transform) if match is not None else None
        if (match is None or math.hypot(jump[0], jump[1]) > cfg.relocalise_max_correction[0]
                or abs(jump[2]) > cfg.relocalise_max_correction[1]):
            self.stats["loop_rejected"] += 1
            return False
        self._add_match(anchor, idx, match, "loop")
        return True

    def _edge_noise(self, match: ScanMatch, sigmas: tuple[float, float, float]
                    ) -> tuple[tuple[float, float, float] | None, np.ndarray | None]:
        """``(sigmas, covariance)`` for an edge from ``match``: the match's own covariance
        when ``information_weighting`` is on, else the fixed ``sigmas``."""
        if not self.config.information_weighting:
            return sigmas, None
        return None, match.covariance(sigmas, self.config.information_max_sigma)

    def _add_match(self, i: int, j: int, match: ScanMatch, kind: str) -> None:
        """Add ``match`` (``i``'s frame to ``j``'s) as a ``"scan"`` edge or a ``"loop"``
        closure with its noise."""
        cfg = self.config
        if kind == "scan":
            sig, cov = self._edge_noise(match, cfg.scan_sigmas)
            self.graph.add_between(i, j, match.transform, sig, "scan", covariance=cov)
        else:
            sig, cov = self._edge_noise(match, cfg.loop_sigmas)
            self.graph.add_loop_closure(i, j, match.transform, sig, covariance=cov)
            self.loop_closures.append((i, j))

    def _submap(self, frames: list[Keyframe], ref_pose: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """Points of ``frames`` in the frame of the map pose ``ref_pose`` and their surface
        normals (each keyframe's own, facing its lidar), both ``n x 2``."""
        clouds, normals = [], []
        for k in frames:
            rel = relative(ref_pose, self.graph.pose(k.index))
            clouds.append(transform_points(rel, k.points))
            normals.append(transform_points(np.array([0.0, 0.0, rel[2]]), k.normals))
        return np.vstack(clouds), np.vstack(normals)

    def _normals(self, points: np.ndarray) -> np.ndarray:
        """Surface normals of one scan's ``points`` (base frame), facing the lidar."""
        return surface_normals(points, self.config.sensor_pose[:2])

    def _match(
        self, target: tuple[np.ndarray, np.ndarray], source: np.ndarray, guess: np.ndarray,
        min_fitness: float, loop: bool = False,
    ) -> ScanMatch | None:
        """Match the keyframe points ``source`` against ``target`` (a :meth:`_submap`):
        the match if acceptable, else ``None``."""
        cfg = self.config
        points, normals = target
        facing = {"target_normals": normals,
                  "source_normals": self._normals(source)} if cfg.facing_surfaces else {}
        try:
            m = match_scans(points, source, guess, method=cfg.scan_method, **facing)
        except ScanMatchError:
            return None
        jump = relative(guess, m.transform)
        # small-gicp's convergence test is strict for noisy 2-D scans: a match that ran out
        # of iterations with almost every point an inlier and a small RMSE is used too.
        good = m.acceptable(min_fitness, cfg.max_rmse) or (
            m.fitness >= max(min_fitness, cfg.unconverged_min_fitness) and m.rmse <= cfg.max_rmse)
        if (not good
                or math.hypot(jump[0], jump[1]) > cfg.max_correction[0]
                or abs(jump[2]) > cfg.max_correction[1]
                or (loop and m.degeneracy() < cfg.loop_min_degeneracy)):
            return None
        return m

    def _close_loops(self, idx: int, points: np.ndarray) -> None:
        cfg = self.config
        if idx < cfg.loop_min_separation:
            return
        if self.loop_closures and idx - self.loop_closures[-1][1] < cfg.loop_interval:
            return
        poses = self.graph.poses()
        here = poses[idx]
        older = poses[: idx - cfg.loop_min_separation + 1]
        dist = np.hypot(older[:, 0] - here[0], older[:, 1] - here[1])
        order = [int(k) for k in np.argsort(dist) if dist[k] <= cfg.loop_search_radius]
        if cfg.loop_oldest_first:
            order.sort()
        for k in order[: cfg.loop_max_candidates]:
            self.stats["loop_tried"] += 1
            nbrs = [f for f in self.keyframes[max(k - 1, 0): k + 2] if f.index < idx]
            target = self._submap(nbrs, poses[k])
            guess = relative(poses[k], here)
            match = self._match(target, points, guess, cfg.loop_min_fitness, loop=True)
            if match is None:
                self.stats["loop_rejected"] += 1
                continue
            self._add_match(k, idx, match, "loop")
            self.graph.optimize()
            self.map_revision += 1
            return

