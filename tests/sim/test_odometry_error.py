"""Odometry error in both simulators: encoders that imply a wrong wheel radius and track,
plus a seeded random walk, so dead reckoning drifts while ground truth does not."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from taskprio.kinematics.unicycle import body_velocity
from taskprio.missions import ScenarioError, load_scenario
from taskprio.navigation.dead_reckoning import DeadReckoning
from taskprio.robots.params import TURTLEBOT
from taskprio.sim.kinematic import KinematicSim
from taskprio.sim.odometry import EncoderModel
from taskprio.sim.world import World

ERRORS = {"wheel_radius_error": (0.01, -0.01), "wheel_track_error": 0.02}
R, B = TURTLEBOT.wheel_radius, TURTLEBOT.wheel_separation


def test_reported_angles_equal_odometry_with_the_wrong_geometry():
    enc = EncoderModel(World(**ERRORS))
    true = np.array([[0.0, 0.0], [3.0, 2.0], [5.0, 6.0]])
    rep = []
    for t in true:
        enc.advance(t)
        rep.append(enc.positions())
    rep = np.array(rep)
    for k in (1, 2):
        d_true, d_rep = true[k] - true[k - 1], rep[k] - rep[k - 1]
        # Odometry with radii r(1 + e) and track b(1 + e_t) on the true angles ...
        wrong = body_velocity(d_true[0] * 1.01, d_true[1] * 0.99, R, B * 1.02)
        # ... is what the nominal geometry makes of the reported angles.
        assert np.allclose(body_velocity(d_rep[0], d_rep[1], R, B), wrong, atol=1e-12)
    # Straight ahead at 2 rad/s: the encoders read a slight turn (radii 1 % apart).
    d = (1.98 - 2.02) / 1.02
    assert np.allclose(enc.velocities(np.array([2.0, 2.0])), [2.0 - d / 2, 2.0 + d / 2])
    off = EncoderModel(World())
    off.advance(np.array([1.0, 2.0]))
    assert not off.enabled and np.array_equal(off.positions(), [1.0, 2.0])


def _drive_square(world: World, sim_cls=KinematicSim, dt: float = 0.05, reads: int = 1,
                  **kw):
    """Drive a 2 m square (forward, turn left in place) with dead reckoning."""
    sim = sim_cls(world, **kw)
    dr = DeadReckoning(sim.params, initial_pose=sim.ground_truth_pose(), method="exact")
    dr.update(sim.wheel_joint_positions(), sim.time)
    for _ in range(4):
        for v, w, t in ((0.3, 0.0, 2.0 / 0.3), (0.0, 1.0, math.pi / 2)):
            for _ in range(round(t / dt)):
                sim.command_base_velocity(v, w)
                sim.advance(dt)
                for _ in range(reads):
                    wheels = sim.wheel_joint_positions()
                dr.update(wheels, sim.time)
    sim.stop()
    return sim, dr


def test_kinematic_dead_reckoning_drifts_only_with_odometry_error():
    sim, dr = _drive_square(World())
    assert np.linalg.norm(dr.pose[:2] - sim.ground_truth_pose()[:2]) < 1e-6
    sim, dr = _drive_square(World(**ERRORS, encoder_noise=0.002, seed=4))
    drift = np.linalg.norm(dr.pose[:2] - sim.ground_truth_pose()[:2])
    assert drift > 0.1
    # Seeded: the same world gives the same readings; another seed other noise.
    _, dr2 = _drive_square(World(**ERRORS, encoder_noise=0.002, seed=4))
    assert np.array_equal(dr2.pose, dr.pose)
    _, dr3 = _drive_square(World(**ERRORS, encoder_noise=0.002, seed=5))
    assert not np.allclose(dr3.pose, dr.pose)
    # Reading the encoders more often changes nothing (the noise is drawn per step).
    _, dr4 = _drive_square(World(**ERRORS, encoder_noise=0.002, seed=4), reads=3)
    assert np.array_equal(dr4.pose, dr.pose)
    # The interface is unchanged: two angles, two rates, finite.
    assert sim.wheel_joint_positions().shape == (2,)
    assert sim.wheel_joint_velocities().shape == (2,)


def test_mujoco_dead_reckoning_drifts_with_odometry_error():
    pytest.importorskip("mujoco")
    from taskprio.sim.mujoco import MujocoSim

    base = World(start_arm=TURTLEBOT.arm.home)
    clean_sim, clean = _drive_square(base, MujocoSim, render=False)
    err_sim, err = _drive_square(dataclasses.replace(base, **ERRORS), MujocoSim, render=False)
    clean_drift = np.linalg.norm(clean.pose[:2] - clean_sim.ground_truth_pose()[:2])
    err_drift = np.linalg.norm(err.pose[:2] - err_sim.ground_truth_pose()[:2])
    assert err_drift > 0.1 and err_drift > 5 * clean_drift


def test_bad_odometry_error_values():
    with pytest.raises(ValueError, match="wheel_radius_error"):
        World(wheel_radius_error=(0.1,))
    with pytest.raises(ValueError, match="wheel_track_error"):
        World(wheel_track_error=math.nan)
    with pytest.raises(ValueError, match="encoder_noise"):
        World(encoder_noise=-1.0)


def test_scenario_keys(tmp_path):
    text = ('[mission]\nname = "G"\n[world]\nwheel_radius_error = [0.01, -0.02]\n'
            'wheel_track_error = 0.03\nencoder_noise = 0.001\n[[boxes]]\nname = "b"\n'
            'position = [0.5, 0]\n[targets]\nobject = "b"\nplace = [1, 1]\n')
    path = tmp_path / "s.toml"
    path.write_text(text)
    w = load_scenario(path).world
    assert w.wheel_radius_error == (0.01, -0.02) and w.wheel_track_error == 0.03
    assert w.encoder_noise == 0.001
    assert load_scenario(path).with_seed(3).world.wheel_track_error == 0.03
    path.write_text(text.replace("encoder_noise = 0.001", "encoder_noise = -1"))
    with pytest.raises(ScenarioError, match=r"world\.encoder_noise"):
        load_scenario(path)
    path.write_text(text.replace("[0.01, -0.02]", "[0.01]"))
    with pytest.raises(ScenarioError, match=r"world\.wheel_radius_error"):
        load_scenario(path)
