"""One test suite for every :class:`RobotInterface` simulator ("kinematic" and "mujoco").

Each test builds its simulator through :func:`taskprio.sim.make_sim`; the MuJoCo cases are
skipped while ``taskprio.sim.mujoco.MujocoSim`` cannot be imported. Tolerances are exact
for the kinematic simulator and loose for MuJoCo (actuator lag, wheel slip). MuJoCo cases
simulate only a few seconds each.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator

import numpy as np
import pytest

from taskprio.robots.params import TURTLEBOT
from taskprio.sim import (
    Box,
    CommandError,
    CylinderObstacle,
    NotAvailableError,
    RobotInterface,
    World,
    make_sim,
)
from tests.helpers import COMMAND_ZETAS

KINDS = ("kinematic", "mujoco")
HOME = TURTLEBOT.arm.home
LOWER = np.array(TURTLEBOT.arm.lower_limits)
UPPER = np.array(TURTLEBOT.arm.upper_limits)

#: Tolerances per simulator: time (s), joint angle (rad), base position (m), yaw (rad),
#: relative error of a commanded rate.
TOL = {
    "kinematic": {"time": 1e-9, "joint": 1e-9, "pos": 1e-9, "yaw": 1e-9, "rate": 1e-9},
    "mujoco": {"time": 5e-3, "joint": 0.05, "pos": 0.05, "yaw": 0.1, "rate": 0.15},
}


def _require(kind: str) -> None:
    if kind == "mujoco":
        try:
            from taskprio.sim.mujoco import MujocoSim  # noqa: F401
        except ImportError as exc:
            pytest.skip(f"taskprio.sim.mujoco.MujocoSim is not importable yet: {exc}")


SimFactory = Callable[..., RobotInterface]


@pytest.fixture(params=KINDS)
def kind(request: pytest.FixtureRequest) -> str:
    _require(request.param)
    return request.param


@pytest.fixture
def make(kind: str) -> Iterator[SimFactory]:
    """A factory ``make(**world_kwargs)`` that builds the simulator and closes it afterwards."""
    made: list[RobotInterface] = []

    def factory(**world_kwargs: object) -> RobotInterface:
        world_kwargs.setdefault("start_arm", HOME)
        sim = make_sim(kind, World(**world_kwargs))  # type: ignore[arg-type]
        made.append(sim)
        return sim

    yield factory
    for sim in made:
        sim.close()


def _run(sim: RobotInterface, seconds: float, dt: float = 0.02) -> None:
    for _ in range(round(seconds / dt)):
        sim.advance(dt)


def _yaw_diff(a: float, b: float) -> float:
    return math.atan2(math.sin(a - b), math.cos(a - b))


# ---------------------------------------------------------------------- clock
def test_time_advances_by_dt(make: SimFactory, kind: str) -> None:
    sim = make()
    t0 = sim.time
    sim.advance(0.1)
    assert sim.time == pytest.approx(t0 + 0.1, abs=TOL[kind]["time"])
    for _ in range(10):
        sim.advance(0.02)
    assert sim.time == pytest.approx(t0 + 0.3, abs=TOL[kind]["time"])


# ---------------------------------------------------------------------- arm
def test_arm_joints_move_at_commanded_rate(make: SimFactory, kind: str) -> None:
    sim = make()
    q0 = sim.arm_joint_positions()
    assert q0.shape == (4,)
    rate = np.array([0.2, 0.1, -0.1, -0.2])
    sim.command_arm_velocities(rate)
    _run(sim, 1.0)
    tol = TOL[kind]
    np.testing.assert_allclose(sim.arm_joint_positions() - q0, rate * 1.0, atol=tol["joint"])
    np.testing.assert_allclose(
        sim.arm_joint_velocities(), rate, atol=tol["rate"] * np.max(np.abs(rate)) + 1e-9
    )


def test_arm_joints_stop_at_limits(make: SimFactory, kind: str) -> None:
    sim = make()
    # q1 down to -pi/2, q2 up to 0.05, q3 down to -pi/2, q4 up to pi/2; all overshoot.
    rate = np.array([-1.0, 0.5, -1.0, 1.0])
    sim.command_arm_velocities(rate)
    _run(sim, 3.5)
    q = sim.arm_joint_positions()
    target = np.array([LOWER[0], UPPER[1], LOWER[2], UPPER[3]])
    tol = TOL[kind]["joint"]
    np.testing.assert_allclose(q, target, atol=tol)
    assert np.all(q >= LOWER - tol) and np.all(q <= UPPER + tol)
    np.testing.assert_allclose(sim.arm_joint_velocities(), 0.0, atol=max(tol, 1e-9) * 2)


# ---------------------------------------------------------------------- base
def test_ground_truth_pose_shape(make: SimFactory, kind: str) -> None:
    start = (0.5, -0.2, 0.3)
    sim = make(start_pose=start)
    pose = sim.ground_truth_pose()
    assert pose.shape == (3,)
    assert np.all(np.isfinite(pose))
    np.testing.assert_allclose(pose[:2], start[:2], atol=TOL[kind]["pos"])
    assert abs(_yaw_diff(pose[2], start[2])) <= TOL[kind]["yaw"]


def test_base_moves_forward(make: SimFactory, kind: str) -> None:
    sim = make(start_pose=(0.0, 0.0, 0.0))
    sim.command_base_velocity(0.2, 0.0)
    _run(sim, 2.0)
    x, y, th = sim.ground_truth_pose()
    tol = TOL[kind]
    assert x == pytest.approx(0.4, abs=tol["pos"] + 0.2 * 0.4 * (kind == "mujoco"))
    assert abs(y) <= tol["pos"]
    assert abs(th) <= tol["yaw"]


def test_base_forward_follows_heading(make: SimFactory, kind: str) -> None:
    """Driving forward with theta = pi/2 (facing east) increases y."""
    sim = make(start_pose=(0.0, 0.0, math.pi / 2))
    sim.command_base_velocity(0.2, 0.0)
    _run(sim, 1.5)
    x, y, _ = sim.ground_truth_pose()
    assert y > 0.2
    assert abs(x) <= TOL[kind]["pos"]


def test_positive_yaw_rate_turns_right(make: SimFactory, kind: str) -> None:
    """NED: positive w increases theta, i.e. turns from north towards east (right)."""
    sim = make()
    sim.command_base_velocity(0.0, 0.5)
    _run(sim, 1.0)
    x, y, th = sim.ground_truth_pose()
    assert th == pytest.approx(0.5, abs=TOL[kind]["yaw"] + 0.15 * (kind == "mujoco"))
    assert math.hypot(x, y) <= TOL[kind]["pos"]

    sim2 = make()
    sim2.command_base_velocity(0.2, 0.5)
    _run(sim2, 1.0)
    x2, y2, th2 = sim2.ground_truth_pose()
    assert th2 > 0.3 and x2 > 0.1 and y2 > 0.01  # an arc to the right (east)


def test_wheel_positions_increase_when_driving_forward(make: SimFactory, kind: str) -> None:
    sim = make()
    w0 = sim.wheel_joint_positions()
    assert w0.shape == (2,)
    sim.command_base_velocity(0.2, 0.0)
    _run(sim, 1.0)
    dw = sim.wheel_joint_positions() - w0
    assert np.all(dw > 0.5 * 0.2 / TURTLEBOT.wheel_radius)
    assert np.all(sim.wheel_joint_velocities() > 0)


# ---------------------------------------------------------------------- commands
BAD_COMMANDS: list[tuple[str, Callable[[RobotInterface], None]]] = [
    ("wheel nan", lambda s: s.command_wheel_velocities(math.nan, 0.0)),
    ("wheel inf", lambda s: s.command_wheel_velocities(0.0, math.inf)),
    ("base nan", lambda s: s.command_base_velocity(math.nan, 0.1)),
    ("base inf", lambda s: s.command_base_velocity(0.1, -math.inf)),
    ("arm short", lambda s: s.command_arm_velocities(np.zeros(3))),
    ("arm long", lambda s: s.command_arm_velocities(np.zeros(5))),
    ("arm nan", lambda s: s.command_arm_velocities([0.1, math.nan, 0.0, 0.0])),
    ("arm text", lambda s: s.command_arm_velocities("fast")),  # type: ignore[arg-type]
    ("zeta short", lambda s: s.command_zeta(np.zeros(5))),
    ("zeta nan", lambda s: s.command_zeta([0.1, 0.0, 0.0, 0.0, 0.0, math.nan])),
    ("zeta matrix", lambda s: s.command_zeta(np.zeros((2, 6)))),
    ("arm matrix", lambda s: s.command_arm_velocities(np.zeros((1, 4)))),
    ("arm none", lambda s: s.command_arm_velocities(None)),  # type: ignore[arg-type]
    ("wheel text", lambda s: s.command_wheel_velocities("1", 0.0)),  # type: ignore[arg-type]
    ("base huge", lambda s: s.command_base_velocity(1e308, 1e308)),  # wheel speeds overflow
]


@pytest.mark.parametrize("label, send", BAD_COMMANDS, ids=[b[0] for b in BAD_COMMANDS])
def test_bad_commands_raise_and_send_nothing(
    make: SimFactory, kind: str, label: str, send: Callable[[RobotInterface], None]
) -> None:
    sim = make()
    sim.stop()
    pose0, q0 = sim.ground_truth_pose(), sim.arm_joint_positions()
    clipped0 = sim.clipped_commands
    with pytest.raises(CommandError):
        send(sim)
    np.testing.assert_array_equal(sim.last_wheel_command, 0.0)
    np.testing.assert_array_equal(sim.last_arm_command, 0.0)
    assert sim.clipped_commands == clipped0
    _run(sim, 0.2)
    np.testing.assert_allclose(sim.ground_truth_pose()[:2], pose0[:2], atol=TOL[kind]["pos"])
    np.testing.assert_allclose(sim.arm_joint_positions(), q0, atol=TOL[kind]["joint"])


def test_command_error_is_a_value_error() -> None:
    assert issubclass(CommandError, ValueError)


def test_command_errors_name_the_command_and_the_entry(make: SimFactory) -> None:
    sim = make()
    with pytest.raises(CommandError, match=r"^arm velocity command has non-finite entries "
                                           r"\['dq2'\]: \[0.1, nan, 0.0, 0.0\]$"):
        sim.command_arm_velocities([0.1, math.nan, 0.0, 0.0])
    with pytest.raises(CommandError, match=r"zeta command must have shape \(6,\), got shape"):
        sim.command_zeta(np.zeros(5))
    with pytest.raises(CommandError, match=r"wheel velocity command has non-finite entries "
                                           r"\['right'\]"):
        sim.command_wheel_velocities(0.0, math.inf)
    with pytest.raises(CommandError, match=r"base velocity command .* too large"):
        sim.command_base_velocity(1e308, 0.0)
    big = np.full(10**6, math.nan)
    with pytest.raises(CommandError) as info:
        sim.command_zeta(big)
    assert len(str(info.value)) < 200


def test_a_command_array_is_copied_not_kept(make: SimFactory) -> None:
    sim = make()
    dq = np.array([0.1, 0.0, 0.0, 0.0])
    sim.command_arm_velocities(dq)
    dq[0] = math.nan  # the caller reuses its array
    assert np.all(np.isfinite(sim.last_arm_command))


def test_no_command_shares_memory_with_the_callers_array(make: SimFactory) -> None:
    """The ``_apply_*`` hooks may keep the array they get: it must be the interface's own,
    also when the caller's is a view or an ndarray subclass (``np.asarray`` keeps those)."""
    class Tagged(np.ndarray):
        pass

    sim = make()
    zeta = np.array([0.1, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0])
    for send, values in ((sim.command_arm_velocities, zeta[2:6]),
                         (sim.command_arm_velocities, zeta[2:6].view(Tagged)),
                         (sim.command_zeta, zeta[:6].view(Tagged)),
                         (sim.command_zeta, zeta[:6])):
        send(values)
        wheels, arm = sim.last_wheel_command, sim.last_arm_command
        zeta[:] = math.nan  # the caller reuses its array
        assert np.all(np.isfinite(sim.last_wheel_command)) and np.all(sim.last_arm_command == arm)
        _run(sim, 0.02)
        assert np.all(np.isfinite(sim.arm_joint_positions()))
        np.testing.assert_array_equal(sim.last_wheel_command, wheels)
        zeta[:] = [0.1, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0]


def test_out_of_limit_commands_are_clipped_and_counted(make: SimFactory) -> None:
    sim = make()
    n0 = sim.clipped_commands
    sim.command_wheel_velocities(100.0, -100.0)
    assert sim.clipped_commands == n0 + 2
    np.testing.assert_allclose(sim.last_wheel_command, [sim.max_wheel_speed, -sim.max_wheel_speed])
    sim.command_arm_velocities([5.0, 0.0, -0.1, -7.0])
    assert sim.clipped_commands == n0 + 4
    np.testing.assert_allclose(
        sim.last_arm_command, [sim.max_joint_speed, 0.0, -0.1, -sim.max_joint_speed]
    )
    sim.command_wheel_velocities(1.0, -1.0)  # within limits: not counted
    assert sim.clipped_commands == n0 + 4


def _recording(name: str, apply: Callable[[np.ndarray], None],
               sent: list[tuple[str, str, bytes]]) -> Callable[[np.ndarray], None]:
    """``apply``, noting in ``sent`` what it was given."""
    def record(values: np.ndarray) -> None:
        sent.append((name, values.dtype.str, values.tobytes()))
        apply(values)

    return record


@pytest.mark.parametrize("zeta", COMMAND_ZETAS)
def test_command_zeta_shortcut_sends_what_the_general_way_sends(
    make: SimFactory, kind: str, zeta: list[float]
) -> None:
    """``RobotInterface.command_zeta`` takes a shortcut for a float64 array: the hooks must
    get the very commands (bit for bit) that the way through ``command_base_velocity``
    and ``command_arm_velocities`` gives them, with the same clipping and refusals."""
    fast, general = make(), make()
    assert type(fast)._zeta_shortcut  # the simulators take it
    general._zeta_shortcut = False
    outcomes = []
    for sim in (fast, general):
        sent: list[tuple[str, str, bytes]] = []
        for hook in ("_apply_wheel_velocities", "_apply_arm_velocities"):
            setattr(sim, hook, _recording(hook, getattr(sim, hook), sent))
        try:
            sim.command_zeta(np.array(zeta))
            refused = None
        except CommandError as exc:
            refused = str(exc)
        outcomes.append((refused, sent, sim.last_wheel_command.tobytes(),
                         sim.last_arm_command.tobytes(), sim.clipped_commands))
    assert outcomes[0] == outcomes[1]
    for sim in (fast, general):
        _run(sim, 0.1)
    assert fast.ground_truth_pose().tobytes() == general.ground_truth_pose().tobytes()
    assert fast.arm_joint_positions().tobytes() == general.arm_joint_positions().tobytes()


def test_command_zeta_shortcut_is_off_where_a_command_method_is_overridden() -> None:
    from taskprio.sim import KinematicSim

    class Recording(KinematicSim):
        def command_arm_velocities(self, dq: np.ndarray) -> None:
            self.sent = np.array(dq)
            super().command_arm_velocities(dq)

    assert KinematicSim._zeta_shortcut and not Recording._zeta_shortcut
    sim = Recording(World())
    sim.command_zeta(np.array([0.1, 0.0, 0.2, 0.0, 0.0, 0.0]))
    assert sim.sent.tolist() == [0.2, 0.0, 0.0, 0.0]


def test_stop_stops(make: SimFactory, kind: str) -> None:
    sim = make()
    sim.command_base_velocity(0.2, 0.3)
    sim.command_arm_velocities([0.2, 0.0, 0.0, 0.2])
    _run(sim, 0.5)
    sim.stop()
    np.testing.assert_array_equal(sim.last_wheel_command, 0.0)
    np.testing.assert_array_equal(sim.last_arm_command, 0.0)
    _run(sim, 0.5)  # let MuJoCo settle
    pose, q = sim.ground_truth_pose(), sim.arm_joint_positions()
    _run(sim, 1.0)
    settle = {"kinematic": 1e-12, "mujoco": 0.01}[kind]
    np.testing.assert_allclose(sim.ground_truth_pose(), pose, atol=settle)
    np.testing.assert_allclose(sim.arm_joint_positions(), q, atol=settle)
    np.testing.assert_allclose(sim.arm_joint_velocities(), 0.0, atol=settle)
    np.testing.assert_allclose(sim.wheel_joint_velocities(), 0.0, atol=settle * 10)


# ---------------------------------------------------------------------- suction
def test_suction_does_not_pick_a_far_object(make: SimFactory, kind: str) -> None:
    box = Box.on_floor("far", 2.0, 1.5)
    sim = make(boxes=(box,))
    p0 = sim.object_position("far")
    np.testing.assert_allclose(p0, box.position, atol=TOL[kind]["pos"])
    assert not sim.suction_on
    sim.set_suction(True)
    assert sim.suction_on
    _run(sim, 0.5)
    assert sim.held_object is None
    assert not sim.object_held
    sim.set_suction(False)
    assert not sim.suction_on
    np.testing.assert_allclose(sim.object_position("far"), p0, atol=0.005)


# ---------------------------------------------------------------------- sensors
def test_lidar_angles_point_right_when_positive(make: SimFactory, kind: str) -> None:
    """A post on the robot's right (east, robot facing north) shows at angle +pi/2."""
    sim = make(obstacles=(CylinderObstacle((0.0, 1.0), radius=0.1, height=0.6),))
    try:
        scan = sim.lidar_scan()
    except NotAvailableError:
        pytest.skip(f"{kind} simulator has no lidar")
    assert np.all(np.isnan(scan.ranges) | (scan.ranges > 0))
    finite = np.isfinite(scan.ranges)
    assert finite.any()
    nearest = scan.angles[np.argmin(np.where(finite, scan.ranges, np.inf))]
    assert abs(_yaw_diff(nearest, math.pi / 2)) < 0.1
    assert float(np.min(scan.ranges[finite])) == pytest.approx(0.9, abs=0.05)
