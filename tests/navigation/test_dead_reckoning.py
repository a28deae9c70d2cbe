"""Tests of :class:`taskprio.navigation.dead_reckoning.DeadReckoning`.

Pure maths first (straight lines, arcs, Euler vs exact, bad input), then odometry on the
simulators: exact on the kinematic simulator without slip, a small drift with slip, and a
~1 m square driven on MuJoCo (skipped while ``taskprio.sim.mujoco`` cannot be imported).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from taskprio.kinematics.unicycle import wheel_speeds
from taskprio.navigation import DeadReckoning
from taskprio.robots.params import TURTLEBOT
from taskprio.sim import KinematicSim, RobotInterface, World, make_sim

R, B = TURTLEBOT.wheel_radius, TURTLEBOT.wheel_separation


def _wheel_increments(v: float, w: float, dt: float) -> np.ndarray:
    return np.array(wheel_speeds(v, w, R, B)) * dt


def _yaw_err(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2 * math.pi))


# ---------------------------------------------------------------------- maths
@pytest.mark.parametrize("method", ["euler", "exact"])
def test_straight_line_is_exact(method: str) -> None:
    th = 0.6
    dr = DeadReckoning(initial_pose=(1.0, -2.0, th), method=method)
    wheels = np.array([3.0, -7.0])  # arbitrary encoder offsets
    dr.update(wheels, 10.0)
    for k in range(1, 11):
        wheels = wheels + _wheel_increments(0.3, 0.0, 0.1)
        pose = dr.update(wheels, 10.0 + 0.1 * k)
    np.testing.assert_allclose(pose, [1.0 + 0.3 * math.cos(th), -2.0 + 0.3 * math.sin(th), th],
                               atol=1e-12)
    np.testing.assert_allclose(dr.velocity, [0.3, 0.0], atol=1e-12)


def test_exact_arc_matches_the_circle() -> None:
    v, w, T = 0.2, 0.7, 2.0  # w > 0 turns right (NED): the centre is on the right
    dr = DeadReckoning(method="exact")
    dr.update([0.0, 0.0], 0.0)
    pose = dr.update(_wheel_increments(v, w, T), T)
    rho = v / w
    # Start at the origin facing north; the centre of the circle is at (0, rho) (east).
    expected = [rho * math.sin(w * T), rho * (1 - math.cos(w * T)), w * T]
    np.testing.assert_allclose(pose, expected, atol=1e-12)
    np.testing.assert_allclose(dr.velocity, [v, w], atol=1e-12)


def test_euler_converges_to_exact() -> None:
    v, w, T = 0.2, 0.7, 2.0
    exact = DeadReckoning(method="exact")
    exact.update([0.0, 0.0], 0.0)
    target = exact.update(_wheel_increments(v, w, T), T)
    errors = []
    for n in (10, 100, 1000):
        dr = DeadReckoning(method="euler")
        dr.update([0.0, 0.0], 0.0)
        dt = T / n
        for k in range(1, n + 1):
            dr.update(_wheel_increments(v, w, dt * k), dt * k)
        errors.append(float(np.linalg.norm(dr.pose[:2] - target[:2])))
        assert dr.pose[2] == pytest.approx(target[2], abs=1e-12)  # heading is exact
    assert errors[0] > errors[1] > errors[2] > 0
    assert errors[1] / errors[2] == pytest.approx(10, rel=0.1)  # first order


def test_euler_single_step_is_eq_25() -> None:
    v, w, dt, th = 0.3, 0.5, 0.4, 0.2
    dr = DeadReckoning(initial_pose=(0.0, 0.0, th), method="euler")
    dr.update([0.0, 0.0], 0.0)
    pose = dr.update(_wheel_increments(v, w, dt), dt)
    np.testing.assert_allclose(
        pose, [v * math.cos(th) * dt, v * math.sin(th) * dt, th + w * dt], atol=1e-12
    )


def test_turn_in_place_and_sign() -> None:
    dr = DeadReckoning()
    dr.update([0.0, 0.0], 0.0)
    pose = dr.update([1.0, -1.0], 1.0)  # left wheel forward: turn right, theta increases
    np.testing.assert_allclose(pose, [0.0, 0.0, 2 * R / B], atol=1e-12)
    assert dr.velocity[1] > 0


def test_heading_is_wrapped() -> None:
    dr = DeadReckoning(initial_pose=(0.0, 0.0, 3.0))
    dr.update([0.0, 0.0], 0.0)
    phi = 0.5 * B / (2 * R)  # +0.5 rad of yaw
    th = dr.update([phi, -phi], 1.0)[2]
    assert -math.pi < th <= math.pi
    assert th == pytest.approx(3.5 - 2 * math.pi)


def test_first_update_initialises_and_bad_dt_is_ignored() -> None:
    dr = DeadReckoning(initial_pose=(1.0, 2.0, 0.3))
    assert not dr.initialised and dr.time is None
    pose = dr.update([100.0, -50.0], 5.0)  # large encoder offsets do not move the pose
    np.testing.assert_array_equal(pose, [1.0, 2.0, 0.3])
    assert dr.initialised and dr.time == 5.0
    np.testing.assert_array_equal(dr.velocity, [0.0, 0.0])
    # dt = 0 and dt < 0 are ignored; the next good sample integrates from the last good one.
    np.testing.assert_array_equal(dr.update([101.0, -49.0], 5.0), pose)
    np.testing.assert_array_equal(dr.update([102.0, -48.0], 4.0), pose)
    assert dr.time == 5.0
    moved = dr.update([101.0, -49.0], 6.0)  # +1 rad on both wheels since t = 5
    np.testing.assert_allclose(
        moved, [1.0 + R * math.cos(0.3), 2.0 + R * math.sin(0.3), 0.3], atol=1e-12
    )


def test_reset() -> None:
    dr = DeadReckoning()
    dr.update([0.0, 0.0], 0.0)
    dr.update([1.0, 1.0], 1.0)
    dr.reset((5.0, 6.0, -1.0))
    assert not dr.initialised
    np.testing.assert_array_equal(dr.pose, [5.0, 6.0, -1.0])
    np.testing.assert_array_equal(dr.velocity, [0.0, 0.0])
    np.testing.assert_array_equal(dr.update([9.0, 9.0], 3.0), [5.0, 6.0, -1.0])


@pytest.mark.parametrize(
    "wheels, time, match",
    [
        ([math.nan, 0.0], 1.0, "wheel_positions"),
        ([0.0, math.inf], 1.0, "wheel_positions"),
        ([0.0, 0.0, 0.0], 1.0, "wheel_positions"),
        ("left", 1.0, "wheel_positions"),
        ([0.0, 0.0], math.nan, "time"),
        ([0.0, 0.0], "now", "time"),
    ],
)
def test_bad_input_raises_value_error(wheels: object, time: object, match: str) -> None:
    dr = DeadReckoning()
    dr.update([0.0, 0.0], 0.0)
    with pytest.raises(ValueError, match=match):
        dr.update(wheels, time)  # type: ignore[arg-type]
    np.testing.assert_array_equal(dr.pose, [0.0, 0.0, 0.0])  # state untouched
    assert dr.time == 0.0


def test_bad_constructor_arguments() -> None:
    with pytest.raises(ValueError, match="'rk4'"):
        DeadReckoning(method="rk4")
    with pytest.raises(ValueError, match="pose"):
        DeadReckoning(initial_pose=(0.0, math.nan, 0.0))
    with pytest.raises(ValueError, match="pose"):
        DeadReckoning(initial_pose=(0.0, 0.0))  # type: ignore[arg-type]


# ---------------------------------------------------------------------- simulators
def _odometry_run(sim: KinematicSim, dr: DeadReckoning) -> float:
    """Drive a varied command sequence; return the largest odometry position error."""
    rng = np.random.default_rng(0)
    dr.update(sim.wheel_joint_positions(), sim.time)
    worst = 0.0
    for _ in range(200):
        sim.command_base_velocity(rng.uniform(-0.3, 0.5), rng.uniform(-1.5, 1.5))
        sim.advance(float(rng.uniform(0.005, 0.1)))
        pose = dr.update(sim.wheel_joint_positions(), sim.time)
        gt = sim.ground_truth_pose()
        worst = max(worst, float(np.linalg.norm(pose[:2] - gt[:2])), _yaw_err(pose[2], gt[2]))
    return worst


def test_odometry_on_kinematic_sim_without_slip_is_exact() -> None:
    world = World(start_pose=(0.5, -1.0, 2.0))
    sim = KinematicSim(world)
    dr = DeadReckoning(initial_pose=world.start_pose, method="exact")
    assert _odometry_run(sim, dr) < 1e-9
    # Euler (eq. 25) is only first-order accurate on arcs.
    sim2 = KinematicSim(world)
    euler = DeadReckoning(initial_pose=world.start_pose, method="euler")
    assert 1e-6 < _odometry_run(sim2, euler) < 0.05


def _drive_square(
    sim: RobotInterface,
    dr: DeadReckoning,
    side: float = 1.0,
    v: float = 0.2,
    w: float = 0.6,
    dt: float = 0.02,
) -> None:
    """Drive a ``side`` m square clockwise seen from above (NED: turn right by +pi/2 in place
    at each corner), with feedback from the dead-reckoning estimate ``dr`` only."""
    max_steps = int(20 * (4 * side / v + 2 * math.pi / w) / dt)
    steps = 0

    def step(v_cmd: float, w_cmd: float) -> None:
        nonlocal steps
        sim.command_base_velocity(v_cmd, w_cmd)
        sim.advance(dt)
        dr.update(sim.wheel_joint_positions(), sim.time)
        steps += 1
        assert steps < max_steps, "the square drive does not finish"

    for _ in range(4):
        start = dr.pose
        while (left := side - float(np.linalg.norm(dr.pose[:2] - start[:2]))) > 1e-3:
            step(min(v, max(0.02, 2.0 * left)), 0.0)
        turned = 0.0
        while (left := math.pi / 2 - turned) > 1e-3:
            before = dr.pose[2]
            step(0.0, min(w, max(0.05, 2.0 * left)))
            turned += math.remainder(dr.pose[2] - before, 2 * math.pi)
        for _ in range(10):
            step(0.0, 0.0)


def _square_drift(sim: RobotInterface) -> tuple[float, float, np.ndarray]:
    for _ in range(25):  # let a dynamic simulator settle on the floor
        sim.advance(0.02)
    dr = DeadReckoning(sim.params, initial_pose=sim.ground_truth_pose(), method="exact")
    dr.update(sim.wheel_joint_positions(), sim.time)
    start = sim.ground_truth_pose()
    _drive_square(sim, dr)
    gt = sim.ground_truth_pose()
    drift = float(np.linalg.norm(dr.pose[:2] - gt[:2]))
    yaw_drift = _yaw_err(dr.pose[2], gt[2])
    print(
        f"\n{type(sim).__name__}: square drive t={sim.time:.1f} s, start {start.round(4)}, "
        f"ground truth {gt.round(4)}, dead reckoning {dr.pose.round(4)}, "
        f"position drift {drift * 100:.2f} cm, heading drift {math.degrees(yaw_drift):.2f} deg"
    )
    return drift, yaw_drift, gt - start


def test_square_drive_on_kinematic_sim_with_slip_drifts_a_little() -> None:
    sim = KinematicSim(World(wheel_slip=0.02, seed=5))
    drift, yaw_drift, _ = _square_drift(sim)
    assert 1e-5 < drift < 0.05
    assert yaw_drift < math.radians(5)


def test_square_drive_on_kinematic_sim_without_slip_closes() -> None:
    sim = KinematicSim(World())
    drift, yaw_drift, moved = _square_drift(sim)
    assert drift < 1e-9 and yaw_drift < 1e-9
    assert np.linalg.norm(moved[:2]) < 0.01  # the square closes on the start
    assert _yaw_err(moved[2], 0.0) < 0.01


def test_square_drive_on_mujoco_drifts_a_little() -> None:
    """About 41 simulated s, under a second of wall time: not marked slow."""
    try:
        from taskprio.sim.mujoco import MujocoSim  # noqa: F401
    except ImportError as exc:
        pytest.skip(f"taskprio.sim.mujoco.MujocoSim is not importable yet: {exc}")
    sim = make_sim("mujoco", World(start_arm=TURTLEBOT.arm.home))
    try:
        drift, yaw_drift, moved = _square_drift(sim)
    finally:
        sim.close()
    # Calibrated wheel contacts: measured 0.1 mm and 0.01 deg over the 4 m square; the
    # wheels still slip a little, so the drift is not zero.
    assert 0.0 < drift < 0.005
    assert 0.0 < yaw_drift < math.radians(0.3)
    # The robot really drove a square: it came back near its start (within the drift).
    assert np.linalg.norm(moved[:2]) < 0.2


@pytest.mark.parametrize("method", ["euler", "exact"])
def test_every_input_form_gives_the_reference_bit_for_bit(method: str) -> None:
    """A float64 array with a float time (the control tick's fast path), a list, and an
    int time all give, bit for bit, the reference: body_velocity + integrate_unicycle on
    numpy arrays (eq. 25 / the arc); the state does not alias the caller's arrays."""
    from taskprio.kinematics.unicycle import body_velocity, integrate_unicycle

    rng = np.random.default_rng(3)
    start = (0.3, -1.2, 3.0)
    fast, slow = (DeadReckoning(initial_pose=start, method=method) for _ in range(2))
    ref_pose, ref_wheels, ref_t = np.array(start), None, None
    wheels = np.zeros(2)
    for k in range(300):
        t = 0.02 * k + (0.0 if k % 7 else 1e-3)
        if k % 50 == 49:
            t -= 0.05  # a reading not after the last one: ignored
        wheels = wheels + rng.normal(0.0, 0.4, 2)
        given = wheels.copy()
        got = fast.update(given, t)
        given[:] = 1e9  # the estimator must have copied the values it keeps
        got[:] = -1e9  # and handed back a copy
        slow.update(wheels.tolist(), int(t) if t.is_integer() else t)
        if ref_t is None:
            ref_wheels, ref_t = wheels.copy(), t
        elif t > ref_t:
            dt = t - ref_t
            d = wheels - ref_wheels
            v, w = body_velocity(d[0] / dt, d[1] / dt, R, B)
            ref_pose = integrate_unicycle(ref_pose, v, w, dt, method=method)
            ref_wheels, ref_t = wheels.copy(), t
            assert fast.velocity.tolist() == [v, w]
        assert fast.pose.tolist() == ref_pose.tolist()
        assert slow.pose.tolist() == ref_pose.tolist()
        assert fast.time == ref_t
