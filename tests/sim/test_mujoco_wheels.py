"""The MuJoCo Kobuki's wheel contacts are calibrated: one contact per wheel at +-b/2, a
rolling radius equal to ``params.wheel_radius``, nothing else touching the floor, and
dead reckoning that drifts only a little (but does drift, through friction)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taskprio.navigation.dead_reckoning import DeadReckoning
from taskprio.robots.params import TURTLEBOT
from taskprio.sim.world import World

mujoco = pytest.importorskip("mujoco")
mujoco_sim = pytest.importorskip("taskprio.sim.mujoco")
MujocoSim = mujoco_sim.MujocoSim
ModelSettings = mujoco_sim.ModelSettings
from taskprio.sim.mujoco.model import wheel_penetration  # noqa: E402

DT = 0.02


def _sim(**settings: object) -> tuple[MujocoSim, DeadReckoning]:
    sim = MujocoSim(World(start_arm=TURTLEBOT.arm.home), render=False,
                    settings=ModelSettings(**settings))
    for _ in range(25):
        sim.advance(DT)
    dr = DeadReckoning(sim.params, initial_pose=sim.ground_truth_pose(), method="exact")
    dr.update(sim.wheel_joint_positions(), sim.time)
    return sim, dr


def _step(sim: MujocoSim, dr: DeadReckoning, zeta: np.ndarray) -> None:
    sim.command_zeta(zeta)
    sim.advance(DT)
    dr.update(sim.wheel_joint_positions(), sim.time)


def _settle(sim: MujocoSim, dr: DeadReckoning) -> None:
    for _ in range(25):
        _step(sim, dr, np.zeros(6))


def _errors(sim: MujocoSim, dr: DeadReckoning) -> tuple[float, float]:
    gt = sim.ground_truth_pose()
    return (float(np.linalg.norm(dr.pose[:2] - gt[:2])),
            abs(math.remainder(dr.pose[2] - gt[2], 2 * math.pi)))


def _wheel_contacts(sim: MujocoSim) -> list[tuple[str, np.ndarray, float]]:
    """(wheel side, contact point in the MuJoCo base frame, distance) of each contact of a
    robot geom; fails on any contact of the robot that is not a wheel on the floor."""
    m, d = sim.model, sim.data
    mujoco.mj_forward(m, d)
    base = m.body("base").id
    R, p = d.xmat[base].reshape(3, 3), d.xpos[base]
    out = []
    for i in range(d.ncon):
        c = d.contact[i]
        names = {m.geom(c.geom1).name, m.geom(c.geom2).name}
        if not any(m.body_rootid[m.geom_bodyid[g]] == base for g in (c.geom1, c.geom2)):
            continue  # not the robot (a box on the floor)
        side = next((s for s in ("left", "right") if names == {"floor", f"wheel_{s}_geom"}),
                    None)
        assert side is not None, f"parasitic robot contact {names}"
        out.append((side, R.T @ (c.pos - p), float(c.dist)))
    return out


def test_wheels_touch_the_floor_at_one_point_each_at_the_rolling_radius() -> None:
    sim, dr = _sim()
    r, b = sim.params.wheel_radius, sim.params.wheel_separation
    m, d = sim.model, sim.data
    pen = wheel_penetration(sim.params, sim.settings)
    assert 1e-6 < pen < 1e-4  # stiff: micrometres
    for k in range(150):  # an arc with the arm moving
        t = k * DT
        _step(sim, dr, np.r_[0.25, 0.5, 0.8 * math.sin(t), 0.3, -0.3, 0.5])
        contacts = _wheel_contacts(sim)
        assert sorted(s for s, _, _ in contacts) == ["left", "right"]
        for side, pos, dist in contacts:
            assert pos[0] == pytest.approx(0.0, abs=1e-6)
            assert pos[1] == pytest.approx(b / 2 if side == "left" else -b / 2, abs=1e-6)
            assert -dist == pytest.approx(pen, rel=0.05)
            centre = d.xpos[m.body(f"wheel_{side}").id]
            # Rolling radius: wheel centre to MuJoCo's contact point.
            assert centre[2] - (pos[2] + d.xpos[m.body("base").id][2]) == pytest.approx(
                r, abs=2e-7
            )


def test_straight_drive_odometry_is_calibrated() -> None:
    sim, dr = _sim()
    start, p0 = sim.ground_truth_pose(), dr.pose
    while (left := 1.0 - float(np.linalg.norm(dr.pose[:2] - p0[:2]))) > 1e-3:
        _step(sim, dr, np.r_[min(0.3, max(0.02, 2 * left)), 0.0, np.zeros(4)])
    _settle(sim, dr)
    gt = sim.ground_truth_pose()
    ratio = np.linalg.norm(gt[:2] - start[:2]) / np.linalg.norm(dr.pose[:2] - p0[:2])
    assert ratio == pytest.approx(1.0, abs=1e-3)  # measured 0.9998
    pos, yaw = _errors(sim, dr)
    assert pos < 1.5e-3 and yaw < math.radians(0.05)


def test_turn_in_place_odometry_is_calibrated() -> None:
    sim, dr = _sim()
    turned = 0.0
    while (left := math.pi / 2 - turned) > 1e-3:
        before = dr.pose[2]
        _step(sim, dr, np.r_[0.0, min(0.6, max(0.05, 2 * left)), np.zeros(4)])
        turned += math.remainder(dr.pose[2] - before, 2 * math.pi)
    _settle(sim, dr)
    pos, yaw = _errors(sim, dr)
    assert yaw < 0.003 * math.pi / 2  # under 0.3 % of the turn
    assert pos < 1e-3


def _random_drive(**settings: object) -> tuple[float, float]:
    sim, dr = _sim(**settings)
    rng = np.random.default_rng(5)
    for _ in range(100):
        zeta = np.r_[rng.uniform(-0.1, 0.3), rng.uniform(-0.6, 0.6), rng.uniform(-1, 1, 4)]
        for _ in range(5):
            _step(sim, dr, zeta)
    _settle(sim, dr)
    return _errors(sim, dr)


def test_odometry_drift_is_small_real_and_friction_driven() -> None:
    """Abrupt random commands with the arm moving, about 1.1 m of path: the wheels slip a
    little (measured 1 mm, 0.09 deg), and more on a slippery floor (6 cm, 5 deg)."""
    pos, yaw = _random_drive()
    assert 1e-5 < pos < 0.005
    assert 1e-5 < yaw < math.radians(0.4)
    pos_slippery, yaw_slippery = _random_drive(wheel_friction=0.3)
    assert pos_slippery > 5 * pos and yaw_slippery > 5 * yaw


def test_penetration_compensation_can_be_switched_off() -> None:
    on = MujocoSim(World(), render=False)
    off = MujocoSim(World(), render=False, settings=ModelSettings(compensate_penetration=False))
    r = TURTLEBOT.wheel_radius
    pen = wheel_penetration(TURTLEBOT, on.settings)
    g_on, g_off = on.model.geom("wheel_left_geom"), off.model.geom("wheel_left_geom")
    assert g_on.size[0] == pytest.approx(r + pen / 2, abs=1e-9)
    assert g_off.size[0] == pytest.approx(r, abs=1e-9)
    with pytest.raises(ValueError, match="cone"):
        MujocoSim(World(), render=False, settings=ModelSettings(cone="round"))
