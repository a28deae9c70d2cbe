"""Wheel and base commands move the MuJoCo Kobuki as the unicycle model predicts (within
slip), commands are validated, and runs are deterministic."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taskprio.interface import CommandError
from taskprio.kinematics.unicycle import integrate_unicycle
from taskprio.sim.world import Box, Wall, World

mujoco_sim = pytest.importorskip("taskprio.sim.mujoco")
MujocoSim = mujoco_sim.MujocoSim


def test_forward_command_moves_along_heading() -> None:
    th0 = 0.7
    sim = MujocoSim(World(start_pose=(1.0, -2.0, th0)), render=False)
    sim.command_base_velocity(0.3, 0.0)
    sim.advance(3.0)
    x, y, th = sim.ground_truth_pose()
    dist = math.hypot(x - 1.0, y + 2.0)
    # 0.9 m minus the short acceleration phase and a little slip.
    assert 0.85 < dist < 0.9
    assert math.atan2(y + 2.0, x - 1.0) == pytest.approx(th0, abs=0.01)
    assert th == pytest.approx(th0, abs=0.01)
    left, right = sim.wheel_joint_positions()
    assert left > 0 and right > 0  # positive wheel angles roll forward
    np.testing.assert_allclose(sim.wheel_joint_velocities(), 0.3 / 0.035, rtol=0.01)
    # Odometry from the wheel angles matches the distance but for a little slip (measured
    # 0.01 %): the rolling radius is calibrated.
    odo = 0.5 * (left + right) * sim.params.wheel_radius
    assert odo == pytest.approx(dist, rel=0.002)
    assert (right - left) * sim.params.wheel_radius / sim.params.wheel_separation == (
        pytest.approx(th0 - th, abs=1e-4)
    )


def test_positive_yaw_rate_turns_right_ned() -> None:
    sim = MujocoSim(World(), render=False)
    sim.command_base_velocity(0.2, 0.5)
    sim.advance(2.0)
    x, y, th = sim.ground_truth_pose()
    expected = integrate_unicycle(np.zeros(3), 0.2, 0.5, 2.0, "exact")
    assert th > 0 and y > 0  # NED: positive yaw turns from north towards east
    np.testing.assert_allclose([x, y], expected[:2], atol=0.05)
    assert th == pytest.approx(expected[2], abs=0.06)
    left, right = sim.wheel_joint_velocities()
    assert left > right  # turning right needs the left wheel faster


def test_wheel_commands_turn_in_place() -> None:
    sim = MujocoSim(World(), render=False)
    r, b = sim.params.wheel_radius, sim.params.wheel_separation
    w = 1.0
    sim.command_wheel_velocities(w * b / 2 / r, -w * b / 2 / r)
    sim.advance(2.0)
    x, y, th = sim.ground_truth_pose()
    assert math.hypot(x, y) < 0.01
    assert th == pytest.approx(2.0 * w, rel=0.05)


def test_bad_commands_raise_command_error_and_send_nothing() -> None:
    sim = MujocoSim(World(), render=False)
    with pytest.raises(CommandError):
        sim.command_wheel_velocities(float("nan"), 0.0)
    with pytest.raises(CommandError):
        sim.command_arm_velocities([0.1, 0.2])
    with pytest.raises(CommandError):
        sim.command_zeta([0.1, 0.0, 0.0, 0.0, math.inf, 0.0])
    with pytest.raises(CommandError):
        sim.command_base_velocity("fast", 0.0)  # type: ignore[arg-type]
    sim.advance(0.5)
    assert np.allclose(sim.ground_truth_pose(), 0.0, atol=1e-6)
    assert np.allclose(sim.arm_joint_velocities(), 0.0, atol=1e-6)
    with pytest.raises(ValueError, match="dt"):
        sim.advance(-0.1)


def test_over_limit_commands_are_clipped_and_counted() -> None:
    sim = MujocoSim(World(), render=False)
    sim.command_wheel_velocities(100.0, -100.0)
    assert sim.clipped_commands == 2
    np.testing.assert_allclose(sim.last_wheel_command, [20.0, -20.0])


def _run(world: World) -> tuple[np.ndarray, np.ndarray]:
    sim = MujocoSim(world, render=False)
    rng = np.random.default_rng(5)
    for _ in range(20):
        sim.command_zeta(np.r_[rng.uniform(-0.2, 0.4), rng.uniform(-1, 1), rng.uniform(-1, 1, 4)])
        sim.advance(0.1)
    state = np.r_[sim.ground_truth_pose(), sim.arm_joint_positions(), sim.wheel_joint_positions(),
                  sim.object_position("b")]
    return state, sim.lidar_scan().ranges


def test_same_world_and_seed_give_the_same_trajectory() -> None:
    world = World(boxes=(Box.on_floor("b", 0.5, 0.3),), walls=(Wall((3, -2), (3, 2)),),
                  seed=11, lidar_noise=0.01)
    s1, l1 = _run(world)
    s2, l2 = _run(world)
    np.testing.assert_array_equal(s1, s2)
    np.testing.assert_array_equal(l1, l2)
    _, l3 = _run(World(boxes=world.boxes, walls=world.walls, seed=12, lidar_noise=0.01))
    assert not np.array_equal(l1[np.isfinite(l1)], l3[np.isfinite(l3)])
