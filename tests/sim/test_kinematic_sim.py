"""Tests of :class:`taskprio.sim.kinematic.KinematicSim` beyond the common interface."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taskprio.kinematics.unicycle import integrate_unicycle, wheel_speeds
from taskprio.robots.params import TURTLEBOT
from taskprio.robots.turtlebot_swiftpro import TurtlebotSwiftPro
from taskprio.sim import (
    SIM_KINDS,
    Box,
    CylinderObstacle,
    KinematicSim,
    NotAvailableError,
    Wall,
    World,
    make_sim,
)
from tests.helpers import COMMAND_ZETAS

MODEL = TurtlebotSwiftPro()
P = TURTLEBOT
HOME = P.arm.home


def _tip(start_pose: tuple[float, float, float], arm: tuple[float, ...]) -> np.ndarray:
    return MODEL.ee_position(np.array([*start_pose, *arm]))


def _platform_arm() -> tuple[float, float, float, float]:
    """Arm joints that put the cup tip above the platform centre (q1 = -pi/2 points back)."""
    a = P.arm
    reach = P.arm_mount_x - P.platform_x  # horizontal distance from the arm axis, m
    q3 = -math.acos((reach - a.wrist_offset - a.shoulder_offset) / a.upper_arm)
    return (-math.pi / 2, 0.0, q3, 0.0)


# ---------------------------------------------------------------------- factory
def test_make_sim_kinematic_and_unknown_kind() -> None:
    assert isinstance(make_sim("kinematic", World()), KinematicSim)
    assert "kinematic" in SIM_KINDS and "mujoco" in SIM_KINDS
    with pytest.raises(ValueError, match=r"'gazebo'.*kinematic.*mujoco"):
        make_sim("gazebo", World())


def test_make_sim_passes_kwargs() -> None:
    sim = make_sim("kinematic", World(), lidar=False)
    with pytest.raises(NotAvailableError):
        sim.lidar_scan()


def test_rejects_bad_arguments() -> None:
    with pytest.raises(ValueError, match="start_arm"):
        KinematicSim(World(start_arm=(0.0, 0.5, 0.0, 0.0)))
    with pytest.raises(ValueError, match="dt"):
        KinematicSim(World()).advance(-0.1)
    with pytest.raises(ValueError, match="dt"):
        KinematicSim(World()).advance(math.nan)
    with pytest.raises(ValueError, match="pick_tolerance"):
        KinematicSim(World(), pick_tolerance=-1.0)
    with pytest.raises(ValueError, match="wheel_slip"):
        KinematicSim(World(wheel_slip=-0.1))


# ---------------------------------------------------------------------- motion
def test_base_follows_the_exact_arc() -> None:
    start = (0.3, -0.4, 0.7)
    sim = KinematicSim(World(start_pose=start))
    v, w = 0.25, -0.8
    sim.command_base_velocity(v, w)
    sim.advance(1.7)
    expected = integrate_unicycle(np.array(start), v, w, 1.7, method="exact")
    np.testing.assert_allclose(sim.ground_truth_pose(), expected, atol=1e-12)
    # One long step equals many short ones (no sub-steps needed for constant commands).
    sim2 = KinematicSim(World(start_pose=start))
    sim2.command_base_velocity(v, w)
    for _ in range(170):
        sim2.advance(0.01)
    np.testing.assert_allclose(sim2.ground_truth_pose(), expected, atol=1e-9)


def test_full_circle_returns_to_start() -> None:
    sim = KinematicSim(World())
    w = 0.5
    sim.command_base_velocity(0.2, w)
    sim.advance(2 * math.pi / w)
    np.testing.assert_allclose(sim.ground_truth_pose(), [0, 0, 0], atol=1e-9)


def test_wheel_angles_accumulate_the_commands() -> None:
    sim = KinematicSim(World())
    left, right = wheel_speeds(0.2, 0.4, P.wheel_radius, P.wheel_separation)
    sim.command_base_velocity(0.2, 0.4)
    sim.advance(1.0)
    sim.command_wheel_velocities(-1.0, 2.0)
    sim.advance(0.5)
    np.testing.assert_allclose(
        sim.wheel_joint_positions(), [left - 0.5, right + 1.0], atol=1e-12
    )
    np.testing.assert_allclose(sim.wheel_joint_velocities(), [-1.0, 2.0])
    assert left > right  # turning right (w > 0) needs the left wheel faster


def test_configuration_is_pose_and_arm() -> None:
    sim = KinematicSim(World(start_pose=(1.0, 2.0, 0.5), start_arm=HOME))
    q = sim.configuration()
    assert q.shape == (7,)
    np.testing.assert_allclose(q, [1.0, 2.0, 0.5, *HOME])
    np.testing.assert_allclose(sim.ee_position(), MODEL.ee_position(q))


def test_arm_velocity_is_zero_only_into_the_limit() -> None:
    sim = KinematicSim(World())
    sim.command_arm_velocities([0.0, 1.0, 0.0, 0.0])
    sim.advance(1.0)
    assert sim.arm_joint_positions()[1] == pytest.approx(P.arm.upper_limits[1])
    assert sim.arm_joint_velocities()[1] == 0.0
    sim.command_arm_velocities([0.0, -0.5, 0.0, 0.0])  # back out of the stop
    assert sim.arm_joint_velocities()[1] == -0.5
    sim.advance(0.2)
    assert sim.arm_joint_positions()[1] == pytest.approx(P.arm.upper_limits[1] - 0.1)


# ---------------------------------------------------------------------- slip
def _drive(sim: KinematicSim) -> np.ndarray:
    sim.command_base_velocity(0.3, 0.2)
    for _ in range(100):
        sim.advance(0.05)
    return sim.ground_truth_pose()


def test_wheel_slip_is_deterministic_for_a_seed() -> None:
    a = _drive(KinematicSim(World(wheel_slip=0.05, seed=3)))
    b = _drive(KinematicSim(World(wheel_slip=0.05, seed=3)))
    c = _drive(KinematicSim(World(wheel_slip=0.05, seed=4)))
    exact = _drive(KinematicSim(World()))
    np.testing.assert_array_equal(a, b)
    assert np.linalg.norm(a[:2] - c[:2]) > 1e-6
    assert 1e-6 < np.linalg.norm(a[:2] - exact[:2]) < 0.2


def test_wheel_slip_does_not_change_the_encoders() -> None:
    slip = KinematicSim(World(wheel_slip=0.1, seed=1))
    exact = KinematicSim(World())
    for sim in (slip, exact):
        _drive(sim)
    np.testing.assert_allclose(slip.wheel_joint_positions(), exact.wheel_joint_positions())


def test_lidar_reads_do_not_change_the_motion() -> None:
    a = KinematicSim(World(wheel_slip=0.05, lidar_noise=0.01, seed=2))
    b = KinematicSim(World(wheel_slip=0.05, lidar_noise=0.01, seed=2))
    a.lidar_scan()
    np.testing.assert_array_equal(_drive(a), _drive(b))


# ---------------------------------------------------------------------- suction
def _box_under_cup(arm: tuple[float, ...], gap: float = 0.0, dx: float = 0.01,
                   start: tuple[float, float, float] = (0.0, 0.0, 0.0), **kw: object) -> Box:
    """A 6 cm box whose top face is ``gap`` m below the cup tip, ``dx`` m off-centre."""
    tip = _tip(start, arm)
    size = kw.pop("size", (0.06, 0.06, 0.06))
    centre = tip + np.array([dx, 0.0, gap + size[2] / 2])  # type: ignore[index]
    return Box(name=kw.pop("name", "box"), size=size, position=tuple(centre), **kw)  # type: ignore[arg-type]


def test_pick_when_the_cup_touches_the_top_face() -> None:
    arm = (0.3, -0.4, -0.5, 0.1)
    box = _box_under_cup(arm, gap=0.003)
    sim = KinematicSim(World(start_arm=arm, boxes=(box,)))
    sim.set_suction(True)
    assert sim.held_object == "box"
    assert sim.object_held
    # The top centre now sits at the cup tip.
    top = sim.object_position("box") - np.array([0.0, 0.0, 0.03])
    np.testing.assert_allclose(top, sim.ee_position(), atol=1e-12)


@pytest.mark.parametrize("gap, dx", [(0.01, 0.0), (-0.01, 0.0), (0.0, 0.035)])
def test_no_pick_when_not_touching(gap: float, dx: float) -> None:
    arm = (0.3, -0.4, -0.5, 0.1)
    box = _box_under_cup(arm, gap=gap, dx=dx)
    sim = KinematicSim(World(start_arm=arm, boxes=(box,)))
    sim.set_suction(True)
    assert sim.held_object is None
    np.testing.assert_allclose(sim.object_position("box"), box.position)


def test_pump_on_picks_when_the_cup_comes_down() -> None:
    arm = (0.0, -0.4, -0.5, 0.0)
    box = _box_under_cup(arm, gap=0.02, dx=0.0)
    sim = KinematicSim(World(start_arm=arm, boxes=(box,)))
    sim.set_suction(True)
    assert sim.held_object is None
    sim.command_arm_velocities([0.0, 0.0, -0.2, 0.0])  # q3 down lowers the cup
    for _ in range(100):
        sim.advance(0.01)
        if sim.object_held:
            break
    assert sim.held_object == "box"


def test_held_box_follows_the_cup_and_turns_with_it() -> None:
    arm = (0.3, -0.4, -0.5, 0.1)
    box = _box_under_cup(arm, gap=0.0, yaw=0.2)
    sim = KinematicSim(World(start_arm=arm, boxes=(box,)))
    sim.set_suction(True)
    yaw0 = sim.object_yaw("box")
    ee_yaw0 = MODEL.ee_yaw(sim.configuration())
    sim.command_base_velocity(0.2, 0.3)
    sim.command_arm_velocities([0.1, 0.05, 0.0, -0.2])
    for _ in range(50):
        sim.advance(0.02)
    top = sim.object_position("box") - np.array([0.0, 0.0, 0.03])
    np.testing.assert_allclose(top, sim.ee_position(), atol=1e-12)
    turned = MODEL.ee_yaw(sim.configuration()) - ee_yaw0
    assert math.remainder(sim.object_yaw("box") - yaw0 - turned, 2 * math.pi) == pytest.approx(
        0.0, abs=1e-9
    )


def test_released_box_drops_to_the_floor() -> None:
    arm = (0.3, -0.4, -0.5, 0.1)
    box = _box_under_cup(arm)
    sim = KinematicSim(World(start_arm=arm, boxes=(box,)))
    sim.set_suction(True)
    held = sim.object_position("box")
    sim.set_suction(False)
    assert sim.held_object is None and not sim.suction_on
    p = sim.object_position("box")
    np.testing.assert_allclose(p, [held[0], held[1], -0.03], atol=1e-12)
    sim.command_base_velocity(0.3, 0.0)
    sim.advance(1.0)
    np.testing.assert_allclose(sim.object_position("box"), p)  # stays on the floor


def test_released_box_lands_on_the_platform_and_rides_with_the_base() -> None:
    arm = _platform_arm()
    tip = _tip((0.0, 0.0, 0.0), arm)
    assert tip[0] == pytest.approx(P.platform_x) and abs(tip[1]) < 1e-12
    assert tip[2] + 0.06 < -P.platform_height  # a 6 cm box hangs clear of the platform
    box = _box_under_cup(arm, dx=0.0)
    sim = KinematicSim(World(start_arm=arm, boxes=(box,)))
    sim.set_suction(True)
    assert sim.held_object == "box"
    sim.set_suction(False)
    p = sim.object_position("box")
    np.testing.assert_allclose(p, [P.platform_x, 0.0, -P.platform_height - 0.03], atol=1e-12)
    sim.command_base_velocity(0.2, 0.5)
    sim.command_arm_velocities([0.5, 0.0, 0.0, 0.0])  # the arm leaves; the box stays
    sim.advance(2.0)
    x, y, th = sim.ground_truth_pose()
    expected = [x + P.platform_x * math.cos(th), y + P.platform_x * math.sin(th), p[2]]
    np.testing.assert_allclose(sim.object_position("box"), expected, atol=1e-12)


def test_released_box_lands_on_another_box() -> None:
    arm = (0.3, -0.4, -0.5, 0.1)
    tip = _tip((0.0, 0.0, 0.0), arm)
    lower = Box.on_floor("lower", tip[0], tip[1], size=(0.1, 0.1, 0.06))
    upper = _box_under_cup(arm, name="upper")
    assert upper.position[2] + 0.03 < -0.06  # hangs above the lower box
    sim = KinematicSim(World(start_arm=arm, boxes=(lower, upper)))
    sim.set_suction(True)
    assert sim.held_object == "upper"
    sim.set_suction(False)
    np.testing.assert_allclose(sim.object_position("upper")[2], -0.06 - 0.03)


def test_unknown_object_raises_key_error_naming_the_objects() -> None:
    sim = KinematicSim(World(boxes=(Box.on_floor("a", 1.0, 0.0),)))
    with pytest.raises(KeyError, match="'a'"):
        sim.object_position("nope")


# ---------------------------------------------------------------------- sensors
def test_no_camera() -> None:
    sim = KinematicSim(World())
    with pytest.raises(NotAvailableError):
        sim.camera_image()
    with pytest.raises(NotAvailableError):
        sim.camera_info()


def _ray(scan, angle: float) -> float:  # type: ignore[no-untyped-def]
    i = int(np.argmin(np.abs(np.remainder(scan.angles - angle + math.pi, 2 * math.pi) - math.pi)))
    return float(scan.ranges[i])


def test_lidar_scan_geometry() -> None:
    world = World(
        walls=(Wall((2.0, -1.0), (2.0, 1.0), thickness=0.04),),
        obstacles=(CylinderObstacle((0.0, 1.0), radius=0.1),),
        boxes=(Box.on_floor("b", -1.0, 0.0, size=(0.2, 0.3, 0.06)),),
    )
    scan = KinematicSim(world).lidar_scan()
    assert len(scan.ranges) == P.lidar_rays
    assert scan.angle_min == pytest.approx(-math.pi)
    assert scan.angle_increment == pytest.approx(2 * math.pi / P.lidar_rays)
    assert scan.range_min == P.lidar_range[0] and scan.range_max == P.lidar_range[1]
    lx = P.lidar_x
    assert _ray(scan, 0.0) == pytest.approx(2.0 - 0.02 - lx)  # wall ahead
    assert _ray(scan, math.pi / 2) == pytest.approx(1.0 - math.sqrt(0.1**2 - lx**2))
    assert _ray(scan, math.pi) == pytest.approx(1.0 - 0.1 + lx)  # box behind
    assert _ray(scan, -math.pi / 2) == math.inf  # nothing on the left


def test_lidar_turns_with_the_robot() -> None:
    """Facing east (theta = pi/2) the wall at x = 2 is on the robot's left (-pi/2)."""
    world = World(start_pose=(0.0, 0.0, math.pi / 2), walls=(Wall((2.0, -3.0), (2.0, 3.0)),))
    scan = KinematicSim(world).lidar_scan()
    assert _ray(scan, -math.pi / 2) == pytest.approx(2.0 - 0.025, abs=1e-9)
    assert _ray(scan, math.pi / 2) == math.inf


def test_lidar_rotated_box_and_range_limits() -> None:
    box = Box.on_floor("diamond", 1.0, 0.0, size=(0.2, 0.2, 0.1), yaw=math.pi / 4)
    far = CylinderObstacle((0.0, -20.0), radius=0.5)
    near = CylinderObstacle((-0.08, 0.0), radius=0.01)  # behind, closer than range_min
    scan = KinematicSim(World(boxes=(box,), obstacles=(far, near))).lidar_scan()
    assert _ray(scan, 0.0) == pytest.approx(1.0 - 0.1 * math.sqrt(2) - P.lidar_x)
    assert _ray(scan, -math.pi / 2) == math.inf  # beyond range_max
    assert _ray(scan, math.pi) == math.inf  # closer than range_min
    assert np.all((scan.ranges >= scan.range_min) | np.isinf(scan.ranges))


def test_lidar_noise_is_seeded() -> None:
    world = World(walls=(Wall((2.0, -5.0), (2.0, 5.0)),), lidar_noise=0.01, seed=7)
    a = KinematicSim(world).lidar_scan().ranges
    b = KinematicSim(world).lidar_scan().ranges
    clean = KinematicSim(World(walls=world.walls)).lidar_scan().ranges
    np.testing.assert_array_equal(a, b)
    finite = np.isfinite(clean)
    err = a[finite] - clean[finite]
    assert 0.005 < np.std(err) < 0.02


def test_lidar_ignores_carried_boxes_and_low_objects_in_plane_mode() -> None:
    arm = (0.3, -0.4, -0.5, 0.1)
    held = _box_under_cup(arm, name="held")
    low = Box.on_floor("low", 1.0, 0.0)
    post = CylinderObstacle((-1.0, 0.0), radius=0.1, height=0.5)
    world = World(start_arm=arm, boxes=(held, low), obstacles=(post,))
    sim = KinematicSim(world)
    sim.set_suction(True)
    assert sim.object_held
    scan = sim.lidar_scan()
    assert np.isfinite(_ray(scan, 0.0))  # the low box is seen in 2-D mode
    n_all = int(np.isfinite(scan.ranges).sum())
    plane = KinematicSim(world, lidar_plane_only=True)
    plane.set_suction(True)
    scan2 = plane.lidar_scan()
    assert _ray(scan2, 0.0) == math.inf  # below the lidar plane
    assert np.isfinite(_ray(scan2, math.pi))  # the post crosses it
    # The held box (near the robot) never shows up: only the low box and the post do.
    no_held = KinematicSim(World(boxes=(low,), obstacles=(post,))).lidar_scan()
    assert n_all == int(np.isfinite(no_held.ranges).sum())
    assert scan.time == sim.time


def test_box_pushes_agree_with_the_exact_contact_everywhere_around_the_base() -> None:
    """The broad phase that skips far boxes never skips a contact: for boxes all around the
    base (touching, overlapping, just clear, far), one step moves each box exactly as the
    disc and platform contacts alone would."""
    from taskprio.sim.kinematic import _disc_rectangle_push, _rectangle_push, _rotate

    rng = np.random.default_rng(3)
    pose = np.array([0.4, -0.2, 0.7])
    boxes = []
    for i in range(300):
        r = rng.uniform(0.0, 0.6)
        a = rng.uniform(-math.pi, math.pi)
        size = (rng.uniform(0.04, 0.2), rng.uniform(0.04, 0.2), 0.12)
        xy = pose[:2] + r * np.array([math.cos(a), math.sin(a)])
        boxes.append(Box.on_floor(f"b{i}", float(xy[0]), float(xy[1]), size=size,
                                  yaw=float(rng.uniform(-math.pi, math.pi))))
    sim = KinematicSim(World(start_pose=tuple(pose), boxes=tuple(boxes)), lidar=False)
    before = {b.name: sim.object_position(b.name) for b in boxes}
    sim.advance(0.01)  # standing still: only the pushes move boxes
    pose = sim.ground_truth_pose()  # (the yaw is wrapped again, to the last bit)
    plat_c = pose[:2] + _rotate(np.array([P.platform_x, P.platform_y]), pose[2])
    moved = 0
    for b in boxes:
        p = before[b.name][:2].copy()
        half = 0.5 * np.asarray(b.size)[:2]
        p += _disc_rectangle_push(pose[:2], P.body_radius, p, half, b.yaw)
        p += _rectangle_push(plat_c, 0.5 * np.asarray(P.platform_size), pose[2], p, half,
                             b.yaw)
        assert sim.object_position(b.name)[:2].tolist() == p.tolist(), b.name
        moved += bool(np.any(p != before[b.name][:2]))
    assert 20 < moved < 280  # both cases occur


# --------------------------------------------------------------- command_zeta's shortcut
def _command_state(sim: KinematicSim) -> dict:
    """Every plain attribute of the simulator (arrays as bytes): what a command changed."""
    state = {}
    for name, value in vars(sim).items():
        if name == "_zeta_shortcut":
            continue
        if isinstance(value, np.ndarray):
            state[name] = (value.dtype.str, value.shape, value.tobytes())
        elif value is None or isinstance(value, bool | int | float | str):
            state[name] = value
    return state


@pytest.mark.parametrize("zeta", COMMAND_ZETAS)
@pytest.mark.parametrize("kind", ["float64", "float32", "list"])
def test_command_zeta_shortcut_sends_what_the_interface_sends(zeta, kind) -> None:
    from taskprio.interface import CommandError

    fast, general = KinematicSim(World()), KinematicSim(World())
    general._zeta_shortcut = False  # through command_base_velocity and command_arm_velocities
    with np.errstate(over="ignore"):  # 1e300 as float32 is inf: refused as well
        value = {"float64": np.array(zeta), "float32": np.array(zeta, dtype=np.float32),
                 "list": list(zeta)}[kind]
    outcomes = []
    for sim in (fast, general):
        try:
            sim.command_zeta(value)
            outcomes.append(_command_state(sim))
        except CommandError as exc:
            outcomes.append(("refused", str(exc), _command_state(sim)))
    assert outcomes[0] == outcomes[1]
    for sim in (fast, general):
        sim.advance(0.1)
    assert fast.configuration().tobytes() == general.configuration().tobytes()


def test_command_zeta_shortcut_leaves_overridden_command_methods_in_charge() -> None:
    class Recording(KinematicSim):
        def command_wheel_velocities(self, left: float, right: float) -> None:
            self.sent = (left, right)
            super().command_wheel_velocities(left, right)

    sim = Recording(World())
    sim.command_zeta(np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0]))
    assert sim.sent[0] == pytest.approx(sim.sent[1]) and sim.sent[0] > 0
