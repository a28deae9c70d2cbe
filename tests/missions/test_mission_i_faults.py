"""Mission I under faults and unseen inputs: every run ends in a success that the ground
truth confirms, or in a prompt failure that names the fault; never a hang, a traceback or
a non-finite command.

The mission runs in a 3 m x 3 m room with one wanted box (about 80 s simulated, 10-20 s
wall; the runs that must succeed are marked slow); a :class:`FaultySim` (the kinematic
simulator with hooks on its lidar, camera and clock) injects the faults. The audit these
tests keep is in ``docs/faults.md``.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from taskprio.interface import LaserScan, RobotFaultError
from taskprio.missions import load_scenario, run_mission
from taskprio.missions.slam_estimator import SlamEstimator, scan_problem
from taskprio.sim.kinematic import KinematicSim
from tests.helpers import box_toml, rectangle_walls_toml

ROOM = """
[mission]
name = "I"
timeout_s = 400
camera_rate_hz = 0.5
log_rate_hz = 5
[robot]
start_pose = {start}
[controller]
max_velocity = [0.3, 0.6, 1.0, 1.0, 1.0, 1.0]
[world]
kinematic_camera = true
lidar_noise = 0.01
wheel_radius_error = {wheel_radius_error}
wheel_track_error = {wheel_track_error}
encoder_noise = 0.002
{walls}{boxes}
[targets]
marker_ids = [1]
places = [[0.8, 2.2]]
wall_timeout_s = 240
"""

def room(tmp_path, boxes=(("box1", 2.3, 2.3, 1),), start=(0.6, 0.6, 0.0),
         wheel_radius_error=(0.008, -0.004), wheel_track_error=0.02):  # type: ignore[no-untyped-def]
    text = ROOM.format(
        walls=rectangle_walls_toml(3.0, 3.0),
        start=list(start), wheel_radius_error=list(wheel_radius_error),
        wheel_track_error=wheel_track_error,
        boxes="".join(box_toml(*box) for box in boxes))
    path = tmp_path / "room.toml"
    path.write_text(text)
    return load_scenario(path)


class FaultySim(KinematicSim):
    """The kinematic simulator with fault hooks: ``scan_fault(sim, scan) -> scan``,
    ``image_fault(sim, image) -> image`` and ``advance_fault(sim, dt)`` (called before each
    step; it may raise)."""

    scan_fault = None
    image_fault = None
    advance_fault = None

    def lidar_scan(self) -> LaserScan:
        scan = super().lidar_scan()
        return scan if self.scan_fault is None else self.scan_fault(self, scan)

    def camera_image(self) -> np.ndarray:
        image = super().camera_image()
        return image if self.image_fault is None else self.image_fault(self, image)

    def advance(self, dt: float) -> None:
        if self.advance_fault is not None:
            self.advance_fault(self, dt)
        super().advance(dt)


def run(tmp_path, scenario, robot=None) -> dict:  # type: ignore[no-untyped-def]
    """Run mission I; every wheel command sent must be finite."""
    sent: list[np.ndarray] = []
    result = run_mission(scenario, sim="kinematic", out_dir=tmp_path / "run", quiet=True,
                         make_plots=False, robot=robot,
                         on_tick=lambda ctx: sent.append(ctx.robot.last_wheel_command))
    assert np.isfinite(np.array(sent)).all()
    s = result.summary
    assert s == json.loads((tmp_path / "run" / "summary.json").read_text())
    return s


def placed(s: dict) -> None:
    assert s["success"], s["failure_reason"]
    assert s["objects_placed"] == 1 and s["placed_error_m"]["1"] <= 0.03


def with_ranges(ranges):  # type: ignore[no-untyped-def]
    return lambda scan: dataclasses.replace(scan, ranges=np.asarray(ranges, dtype=float))


# ----------------------------------------------------------------------------- lidar, unit
def scan(ranges, time=1.0) -> LaserScan:  # type: ignore[no-untyped-def]
    ranges = np.asarray(ranges, dtype=float)
    return LaserScan(-math.pi, 2 * math.pi / max(len(ranges), 1), ranges, 0.15, 12.0, time)


@pytest.mark.parametrize(("ranges", "fragment"), [
    (np.full(360, 2.0), ""),
    (np.r_[np.full(300, np.nan), np.full(60, 2.0)], ""),  # 60 valid returns are enough
    (np.zeros(0), "was empty"),
    (np.full(360, np.nan), "0 valid returns of 360 (NaN: 360)"),
    (np.full(360, np.inf), "little within range (open space?)"),
    (np.r_[np.full(350, -np.inf), np.full(10, 2.0)], "10 valid returns"),
    (np.full(360, 0.05), "out of range: 360"),
])
def test_scan_problem_names_what_is_wrong(ranges, fragment):
    problem = scan_problem(scan(ranges))
    assert (problem == "") if not fragment else (fragment in problem), problem


def test_a_scan_whose_time_stamp_does_not_move_on_is_stale():
    assert "stale" in scan_problem(scan(np.full(360, 2.0), time=3.0), last_stamp=3.0)
    assert "time stamp nan" in scan_problem(scan(np.full(360, 2.0), time=math.nan))
    assert "not a LaserScan" in scan_problem(None)


def test_unusable_scans_hold_the_base_then_fail_naming_the_lidar(tmp_path):
    sc = room(tmp_path)
    robot = FaultySim(sc.world)
    est = SlamEstimator(robot, robot.params, sc.world.start_pose)
    dt = 0.02

    def drive(seconds: float) -> None:
        for _ in range(round(seconds / dt)):
            robot.command_base_velocity(0.1, 0.0)
            robot.advance(dt)
            est.update(robot.wheel_joint_positions(), robot.time)

    drive(1.0)
    keyframes = len(est.slam.keyframes)
    assert not est.lidar_holding and not est.lidar_fault
    robot.scan_fault = lambda sim, s: dataclasses.replace(s, ranges=np.full(360, np.nan))
    drive(0.5)
    assert not est.lidar_holding  # a few bad scans: nothing yet
    drive(0.8)
    assert est.lidar_holding and not est.lidar_fault
    drive(2.0)
    assert "lidar: no usable scan for 3." in est.lidar_fault
    assert "NaN: 360" in est.lidar_fault
    assert len(est.slam.keyframes) == keyframes  # nothing bad reached SLAM
    assert est.unusable_scans >= 15
    robot.scan_fault = None
    drive(0.3)
    assert not est.lidar_holding and not est.lidar_fault and est.scan_problem == ""


# ----------------------------------------------------------------------------- lidar, runs
@pytest.mark.slow
def test_scans_with_nan_and_inf_rays_still_succeed(tmp_path):
    sc = room(tmp_path)
    robot = FaultySim(sc.world)
    rng = np.random.default_rng(1)

    def corrupt(sim, s):  # type: ignore[no-untyped-def]
        r = s.ranges.copy()
        u = rng.random(len(r))
        r[u < 0.1] = np.nan
        r[(u >= 0.1) & (u < 0.15)] = np.inf
        r[(u >= 0.15) & (u < 0.17)] = -np.inf
        return dataclasses.replace(s, ranges=r)

    robot.scan_fault = corrupt
    placed(run(tmp_path, sc, robot))


@pytest.mark.slow
def test_a_burst_of_empty_scans_holds_the_base_and_the_mission_goes_on(tmp_path):
    sc = room(tmp_path)
    robot = FaultySim(sc.world)
    held: list[float] = []

    def burst(sim, s):  # type: ignore[no-untyped-def]
        if 10.0 <= sim.time < 12.5:  # while exploring: 2.5 s of empty scans
            if sim.time > 11.3:
                held.append(float(np.abs(sim.last_wheel_command).max()))
            return dataclasses.replace(s, ranges=np.zeros(0))
        return s

    robot.scan_fault = burst
    s = run(tmp_path, sc, robot)
    placed(s)
    assert s["lidar_unusable_scans"] >= 10
    assert held and max(held) == 0.0  # the base stood still while the lidar was blind


@pytest.mark.parametrize(("fault", "fragment"), [
    ("stale", "stale: its time stamp"),
    ("empty", "was empty"),
])
def test_a_lidar_that_stops_fails_promptly_naming_it(tmp_path, fault, fragment):
    sc = room(tmp_path)
    robot = FaultySim(sc.world)
    frozen: dict[str, LaserScan] = {}

    def stop(sim, s):  # type: ignore[no-untyped-def]
        if sim.time < 10.0:
            return s
        if fault == "stale":  # the driver hands out its last scan again and again
            return frozen.setdefault("scan", s)
        return dataclasses.replace(s, ranges=np.zeros(0))

    robot.scan_fault = stop
    s = run(tmp_path, sc, robot)
    assert not s["success"]
    assert s["failure_reason"].startswith("lidar: no usable scan for 3.")
    assert fragment in s["failure_reason"]
    assert 13.0 <= s["sim_time_s"] <= 14.0
    assert not robot.last_wheel_command.any()


def test_nothing_within_lidar_range_fails_at_once_naming_it(tmp_path):
    """A robot in open space (or a lidar that returns nothing): no map, nothing to steer
    by. Before: "area explored but objects never found" after 3.5 s."""
    sc = room(tmp_path)
    robot = FaultySim(sc.world)
    robot.scan_fault = lambda sim, s: dataclasses.replace(s, ranges=np.full(360, np.inf))
    s = run(tmp_path, sc, robot)
    assert not s["success"]
    assert "little within range (open space?)" in s["failure_reason"]
    assert s["sim_time_s"] <= 3.5


# ----------------------------------------------------------------------------- robot faults
class MotorDriverError(RobotFaultError):
    """A robot's own error class."""


def test_a_robot_fault_mid_run_stops_the_base_and_names_it(tmp_path):
    sc = room(tmp_path)
    robot = FaultySim(sc.world)
    moving: list[bool] = []

    def fault(sim, dt):  # type: ignore[no-untyped-def]
        if sim.time > 8.0:
            moving.append(bool(sim.last_wheel_command.any()))
            raise MotorDriverError("motor driver over-current\non the left wheel")

    robot.advance_fault = fault
    s = run(tmp_path, sc, robot)  # returns: a named failure, not an exception
    assert not s["success"]
    assert s["failure_reason"] == ("robot fault (MotorDriverError): motor driver over-current on "
                                   "the left wheel; stop commanded")
    assert moving == [True]  # it was driving when the fault came ...
    assert not robot.last_wheel_command.any()  # ... and was stopped
    assert s["sim_time_s"] == pytest.approx(8.0, abs=0.1)


def test_a_sensor_that_goes_away_mid_run_is_a_named_failure(tmp_path):
    from taskprio.interface import NotAvailableError

    sc = room(tmp_path)
    robot = FaultySim(sc.world)

    def gone(sim, image):  # type: ignore[no-untyped-def]
        if sim.time > 5.0:
            raise NotAvailableError("camera: USB device disconnected")
        return image

    robot.image_fault = gone
    s = run(tmp_path, sc, robot)
    assert not s["success"]
    assert s["failure_reason"].startswith("robot fault (NotAvailableError): camera: USB")


def test_the_cli_reports_an_error_in_one_line_and_keeps_the_traceback(
        tmp_path, monkeypatch, capsys):
    from taskprio.cli import main
    from taskprio.missions import runner

    sc = room(tmp_path)

    def make_sim(kind, world):  # type: ignore[no-untyped-def]
        sim = FaultySim(world)

        def bug(sim, dt):  # type: ignore[no-untyped-def]
            if sim.time > 1.0:
                raise ZeroDivisionError("a bug in the mission code")

        sim.advance_fault = bug
        return sim

    monkeypatch.setattr(runner, "make_sim", make_sim)
    out = tmp_path / "cli"
    assert main(["mission", "I", "--scenario", str(sc.source), "--sim", "kinematic",
                 "--out", str(out), "--quiet", "--no-plots"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "ZeroDivisionError: a bug in the mission code" in err and "traceback.txt" in err
    assert "Traceback (most recent call last)" in (out / "traceback.txt").read_text()
    s = json.loads((out / "summary.json").read_text())
    assert not s["success"] and "ZeroDivisionError" in s["failure_reason"]


# ----------------------------------------------------------------------------- camera
def test_stale_frames_are_the_same_image_although_the_base_moved():
    from taskprio.missions.camera_frames import StaleFrames

    frames = StaleFrames()
    a = np.zeros((4, 4, 3), np.uint8)
    b = a.copy()
    b[0, 0] = 1
    assert not frames.stale(a, [0.0, 0.0, 0.0])  # the first image
    assert not frames.stale(a.copy(), [0.005, 0.0, 0.01])  # standing (nearly) still
    assert frames.stale(a.copy(), [0.1, 0.0, 0.0])  # moved 10 cm: the same image is stale
    assert frames.stale(a.copy(), [0.0, 0.0, 0.2])  # turned: stale too
    assert not frames.stale(b, [0.3, 0.0, 0.0])  # a new image


def test_a_camera_frozen_on_a_marker_fails_naming_the_stale_images(tmp_path):
    """The camera hands out its first image with a marker in it for ever. Before: the
    mission planned the pick from the ghost, drove the arm toward a point 1.5 m off and
    failed after 100 s with "Go To Offset: timed out ... position error 1.554 m"."""
    sc = room(tmp_path)
    robot = FaultySim(sc.world)
    frozen: dict[str, np.ndarray] = {}

    from taskprio.perception import MarkerDetector

    detector = MarkerDetector(robot.camera_info(), sc.targets["marker_size"])

    def freeze(sim, image):  # type: ignore[no-untyped-def]
        # The first image in which a marker is detected (a dark corner of one entering
        # the view is not enough: frozen on that, the mission never finds the marker).
        if "image" not in frozen and image.min() < 50 and detector.detect(image):
            frozen["image"] = image
        return frozen.get("image", image)

    robot.image_fault = freeze
    s = run(tmp_path, sc, robot)
    assert not s["success"]
    assert "marker 1 not seen again" in s["failure_reason"]
    assert "stale images" in s["failure_reason"]
    assert s["sim_time_s"] < 60 and s["camera_stale_frames"] > 10


@pytest.mark.slow
def test_blank_camera_frames_for_a_while_only_delay_the_mission(tmp_path):
    sc = room(tmp_path)
    robot = FaultySim(sc.world)
    robot.image_fault = lambda sim, image: np.zeros_like(image) if sim.time < 40 else image
    placed(run(tmp_path, sc, robot))


def test_a_camera_that_shows_nothing_fails_naming_it(tmp_path):
    """Black images are no view of the floor: they count neither as coverage (the camera
    search would end having "seen" the box's spot: "objects never found") nor as a
    detection; after a minute of nothing else the mission fails naming the camera."""
    sc = room(tmp_path)
    robot = FaultySim(sc.world)
    robot.image_fault = lambda sim, image: np.zeros_like(image)
    s = run(tmp_path, sc, robot)
    assert not s["success"]
    assert s["failure_reason"].startswith("camera: every image black or saturated for 6")
    assert s["sim_time_s"] < 75 and s["camera_blind_images"] > 20
    assert not robot.last_wheel_command.any()


# ----------------------------------------------------------------------------- objects
def test_a_placed_box_pushed_off_its_place_is_no_success(tmp_path):
    """Success means the box is really within 3 cm of its place at the end: a box knocked
    4 cm off after it was placed (as a base driving into it would) fails the run, naming
    the marker and the distance."""
    sc = room(tmp_path)
    robot = FaultySim(sc.world)
    knocked: list[float] = []

    def knock(sim, dt):  # type: ignore[no-untyped-def]
        box = sim._boxes["box1"]
        at_place = np.hypot(*(box.position[:2] - [0.8, 2.2])) < 0.03
        if not knocked and box.parent == "world" and at_place:
            box.position = box.position + np.array([0.04, 0.0, 0.0])
            knocked.append(sim.time)

    robot.advance_fault = knock
    s = run(tmp_path, sc, robot)
    assert knocked
    assert not s["success"]
    assert "marker 1 4." in s["failure_reason"] or "'box1' was pushed 4." in s["failure_reason"]


def hard_room(tmp_path):  # type: ignore[no-untyped-def]
    """The room with a hard start: facing a wall 20 cm in front of the body, a distractor
    10 cm beside it carrying the wanted id's neighbour (2), another with id 0 near the
    wanted box; wheel radii that err by 3 % and -2 % and a track by 6 % (four times the
    default)."""
    return room(tmp_path, boxes=(("box1", 2.3, 2.3, 1), ("d2", 0.6, 1.8, 2), ("d0", 1.6, 2.4, 0)),
                start=(0.40, 1.5, math.pi), wheel_radius_error=(0.03, -0.02),
                wheel_track_error=0.06)


def slipping(robot: KinematicSim, ground: float, start: float, end: float) -> None:
    """From ``start`` to ``end`` (s, simulated) the ground moves only ``ground`` of what
    ``robot``'s wheels drive (and its odometry counts)."""
    real_advance = KinematicSim.advance

    def advance(dt: float) -> None:
        before = robot._pose.copy()
        real_advance(robot, dt)
        if start <= robot.time < end:
            robot._pose = before + ground * (robot._pose - before)

    robot.advance = advance  # type: ignore[method-assign]


@pytest.mark.slow
def test_a_hard_start_worse_odometry_a_slip_burst_and_neighbour_ids_still_succeed(tmp_path):
    """Several unseen inputs at once (:func:`hard_room`); for 3 s of the first spin the
    ground moves only half of what the wheels turn."""
    sc = hard_room(tmp_path)
    robot = FaultySim(sc.world)
    slipping(robot, 0.5, 8.0, 11.0)
    s = run(tmp_path, sc, robot)
    placed(s)
    assert set(s.get("ignored_marker_ids", [])) <= {0, 2}
    assert max(o["pushed_m"] for o in s["objects"].values()) <= s["push_tolerance_m"]


@pytest.mark.slow
@pytest.mark.parametrize(("ground", "start", "end", "planner_seed"), [
    (0.3, 8.0, 14.0, 7),  # 30 % for 6 s of the first spin; before: SLAM 20 deg off, 30 cm
    (0.5, 8.0, 14.0, 1),  # 50 % for 6 s of the first spin
    (0.0, 8.0, 14.0, 1),  # the wheels spin on the spot for 6 s; before: placed 148 cm off
    (0.0, 11.0, 14.0, 1),  # stuck for 3 s of a straight drive; before: 12.5 cm off
])
def test_long_slip_bursts_in_a_spin_or_a_drive_still_succeed(tmp_path, monkeypatch, ground,
                                                             start, end, planner_seed):
    """The wheels slip (the ground moves ``ground`` of what they drive) while the hard
    start's first spin or its first straight drive: scan matching starts from the last
    scan-matched pose plus the odometry since (and, when that fails, from half and none of
    that odometry), so SLAM follows the scans, not the wheels. ``planner_seed``: OMPL's
    seed for the mission's plans (the first case failed with 7, not with 1)."""
    import functools

    from taskprio.missions import navigator
    from taskprio.navigation.planner import PathPlanner

    monkeypatch.setattr(navigator, "PathPlanner", functools.partial(PathPlanner,
                                                                    seed=planner_seed))
    sc = hard_room(tmp_path)
    robot = FaultySim(sc.world)
    slipping(robot, ground, start, end)
    s = run(tmp_path, sc, robot)
    placed(s)
    assert s["slam_error_at_place_m"]["1"] <= 0.02
    assert s["slam_match_stats"]["max_rejected_in_row"] <= 1


def test_a_lidar_whose_ranges_come_scrambled_fails_naming_slam_lost(tmp_path):
    """From t = 10 s the lidar's ranges come in a random order (a faulty driver): every
    scan has valid returns, but none matches the map. Before: the mission went on by wheel
    odometry alone (success by luck, the box 2.0 cm off); now it fails once the wheels
    drove 1 m (or turned half a turn) with no scan matched: at 43 s."""
    sc = room(tmp_path)
    robot = FaultySim(sc.world)
    rng = np.random.default_rng(0)

    def scramble(sim, s):  # type: ignore[no-untyped-def]
        return s if sim.time < 10.0 else dataclasses.replace(s, ranges=rng.permutation(s.ranges))

    robot.scan_fault = scramble
    s = run(tmp_path, sc, robot)
    assert not s["success"]
    assert s["failure_reason"].startswith("SLAM lost: no scan matched the map over the last ")
    assert "a faulty lidar" in s["failure_reason"]
    assert s["sim_time_s"] < 50
    assert not robot.last_wheel_command.any()


@pytest.mark.slow
def test_a_box_the_base_cannot_reach_fails_naming_its_marker(tmp_path):
    """Policy (docs/faults.md): an object the base cannot get to fails the mission at once,
    naming its marker; what was placed before stays placed."""
    extra = """[[walls]]
start = [1.5, 3.0]
end = [1.5, 2.3]
[[walls]]
start = [1.8, 3.0]
end = [1.8, 2.3]
"""
    text = room(tmp_path, boxes=(("box1", 2.5, 0.8, 1), ("box2", 1.65, 2.85, 2))).source \
        .read_text().replace("[targets]\nmarker_ids = [1]\nplaces = [[0.8, 2.2]]",
                             extra + "[targets]\nmarker_ids = [1, 2]\n"
                             "places = [[0.8, 2.2], [2.2, 1.6]]")
    path = tmp_path / "slot.toml"
    path.write_text(text)
    s = run(tmp_path, load_scenario(path))
    assert not s["success"]
    assert "pick vicinity of marker 2 unreachable" in s["failure_reason"]
    assert s["objects_placed"] == 1 and s["placed_error_m"]["1"] <= 0.03


def test_a_marker_seen_once_then_never_again_fails_naming_it(tmp_path):
    """A false detection, or an object taken away: the close search fails naming it."""
    sc = room(tmp_path)
    robot = FaultySim(sc.world)
    seen: list[float] = []
    from taskprio.perception import MarkerDetector

    detector = MarkerDetector(robot.camera_info(), sc.targets["marker_size"])

    def once(sim, image):  # type: ignore[no-untyped-def]
        if seen:
            return np.full_like(image, 128)  # the simulator's empty view
        if image.min() < 50 and detector.detect(image):  # a marker is seen in it
            seen.append(sim.time)
        return image

    robot.image_fault = once
    s = run(tmp_path, sc, robot)
    assert not s["success"]
    assert s["failure_reason"].startswith("Detect_ArUco (close): marker 1 not seen again")
    assert s["sim_time_s"] < 60
