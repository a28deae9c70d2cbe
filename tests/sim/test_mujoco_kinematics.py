"""The MJCF robot agrees with the analytic kinematics (eq. 10-13) and keeps its frames."""

from __future__ import annotations

import numpy as np
import pytest

from taskprio.robots import turtlebot_swiftpro
from taskprio.robots.params import TURTLEBOT
from taskprio.sim.world import World

mujoco_sim = pytest.importorskip("taskprio.sim.mujoco")
MujocoSim = mujoco_sim.MujocoSim

LO = np.array(TURTLEBOT.arm.lower_limits)
HI = np.array(TURTLEBOT.arm.upper_limits)


def _config(sim: MujocoSim) -> np.ndarray:
    return np.r_[sim.ground_truth_pose(), sim.arm_joint_positions()]


def test_ee_site_matches_analytic_model_at_random_configurations() -> None:
    rng = np.random.default_rng(1)
    robot = turtlebot_swiftpro()
    for _ in range(12):
        pose = (rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-np.pi, np.pi))
        arm = rng.uniform(LO, HI)
        sim = MujocoSim(World(start_pose=pose, start_arm=tuple(arm)), render=False)
        q = _config(sim)
        np.testing.assert_allclose(q[:3], pose, atol=1e-9)
        np.testing.assert_allclose(q[3:], arm, atol=1e-9)
        err = np.linalg.norm(sim.ee_position() - robot.ee_position(q))
        assert err < 1e-3, f"EE mismatch {err * 1000:.3f} mm at q={q}"


def test_ee_site_matches_analytic_model_while_moving() -> None:
    """The parallel-linkage constraint holds under dynamics: after random arm and base
    motion the cup tip still agrees with the model evaluated at the measured q."""
    rng = np.random.default_rng(2)
    robot = turtlebot_swiftpro()
    sim = MujocoSim(World(start_arm=TURTLEBOT.arm.home), render=False)
    worst = 0.0
    for _ in range(15):
        sim.command_arm_velocities(rng.uniform(-0.8, 0.8, 4))
        sim.command_base_velocity(rng.uniform(-0.2, 0.3), rng.uniform(-0.8, 0.8))
        sim.advance(0.2)
        q = _config(sim)
        assert np.all(q[3:] >= LO - 0.01) and np.all(q[3:] <= HI + 0.01)
        worst = max(worst, float(np.linalg.norm(sim.ee_position() - robot.ee_position(q))))
    assert worst < 1e-3, f"EE mismatch up to {worst * 1000:.3f} mm while moving"


def test_arm_tracks_velocity_commands_and_stops_at_limits() -> None:
    sim = MujocoSim(World(start_arm=(0.0, -0.5, -0.3, 0.0)), render=False)
    sim.command_arm_velocities([0.5, 0.0, 0.0, -0.5])
    sim.advance(1.0)
    q = sim.arm_joint_positions()
    np.testing.assert_allclose(q, [0.5, -0.5, -0.3, -0.5], atol=0.01)
    np.testing.assert_allclose(sim.arm_joint_velocities(), [0.5, 0, 0, -0.5], atol=0.02)
    sim.command_arm_velocities([0.0, 1.0, -1.0, 0.0])
    sim.advance(2.0)
    q = sim.arm_joint_positions()
    assert q[1] == pytest.approx(HI[1], abs=0.01)  # q2 stops at its upper limit
    assert q[2] == pytest.approx(LO[2], abs=0.01)  # q3 stops at its lower limit


def test_bad_start_arm_raises_value_error() -> None:
    with pytest.raises(ValueError, match="start_arm"):
        MujocoSim(World(start_arm=(0.0, 0.5, 0.0, 0.0)), render=False)


def test_bad_timestep_raises_value_error() -> None:
    with pytest.raises(ValueError, match="timestep"):
        MujocoSim(World(), timestep=0.0, render=False)


def test_shipped_mjcf_matches_the_generator_and_loads(tmp_path) -> None:
    import mujoco

    from taskprio.sim.mujoco.model import SHIPPED_MODEL, write_mjcf

    shipped = SHIPPED_MODEL.read_text()
    fresh = write_mjcf(World(), tmp_path, "fresh").read_text()
    body = shipped.split("-->", 1)[1] if shipped.lstrip().startswith("<!--") else shipped
    assert body.strip() == fresh.strip(), (
        "regenerate with: taskprio mjcf --empty --out src/taskprio/sim/mujoco/assets")
    model = mujoco.MjModel.from_xml_path(str(SHIPPED_MODEL))
    assert model.nu >= 6  # two wheels and the arm joints are actuated


def test_mission_world_mjcf_is_written_with_its_textures(tmp_path) -> None:
    import mujoco

    from taskprio.cli import main

    assert main(["mjcf", "H", "--out", str(tmp_path)]) == 0
    path = tmp_path / "world_H.xml"
    assert path.exists() and any(tmp_path.glob("*.png"))
    mujoco.MjModel.from_xml_path(str(path))
