"""The suction cup grips a box only on its top face, carries it and lets it fall."""

from __future__ import annotations

import numpy as np
import pytest

from taskprio.robots import turtlebot_swiftpro
from taskprio.sim.world import Box, World

mujoco_sim = pytest.importorskip("taskprio.sim.mujoco")
MujocoSim = mujoco_sim.MujocoSim

ARM = (0.0, -1.2, -1.2, 0.0)


def _box_under_cup(dx: float = 0.0, dz: float = 0.0, **kw: object) -> World:
    """A tall box whose top face is ``dz`` below the cup tip, shifted ``dx`` north."""
    ee = turtlebot_swiftpro().ee_position(np.r_[0.0, 0.0, 0.0, ARM])
    height = -ee[2] - dz
    box = Box.on_floor("box", ee[0] + dx, ee[1], size=(0.05, 0.05, height), **kw)
    return World(start_arm=ARM, boxes=(box,))


def test_pick_hold_transport_release() -> None:
    sim = MujocoSim(_box_under_cup(), render=False)
    sim.advance(0.1)
    assert sim.held_object is None and not sim.object_held
    sim.set_suction(True)
    assert sim.suction_on and sim.held_object == "box"
    start = sim.object_position("box")
    # Lift: q2 and q3 up.
    sim.command_arm_velocities([0.0, 0.5, 0.5, 0.0])
    sim.advance(0.8)
    sim.command_arm_velocities(np.zeros(4))
    lifted = sim.object_position("box")
    assert start[2] - lifted[2] > 0.08  # higher (NED z is down)
    offset = lifted - sim.ee_position()
    # Transport: drive and turn; the box keeps its place under the cup.
    sim.command_base_velocity(0.25, 0.4)
    sim.advance(2.0)
    sim.stop()
    sim.advance(0.3)
    moved = sim.object_position("box")
    assert np.linalg.norm(moved[:2] - start[:2]) > 0.3
    np.testing.assert_allclose(moved - sim.ee_position(), offset, atol=3e-3)
    # Release: it falls to the floor and settles upright.
    sim.set_suction(False)
    assert sim.held_object is None and not sim.suction_on
    sim.advance(1.5)
    settled = sim.object_position("box")
    assert settled[2] == pytest.approx(start[2], abs=3e-3)
    sim.advance(0.5)
    np.testing.assert_allclose(sim.object_position("box"), settled, atol=1e-3)


def test_no_pick_when_cup_is_far_from_the_box() -> None:
    for world in (_box_under_cup(dz=0.02), _box_under_cup(dx=0.04)):
        sim = MujocoSim(world, render=False)
        sim.set_suction(True)
        sim.advance(0.3)
        assert sim.held_object is None
        before = sim.object_position("box")
        sim.command_arm_velocities([0.0, 0.5, 0.5, 0.0])
        sim.advance(0.5)
        np.testing.assert_allclose(sim.object_position("box"), before, atol=1e-3)


def test_pump_on_grips_when_the_cup_comes_down_on_the_box() -> None:
    sim = MujocoSim(_box_under_cup(dz=0.03), render=False)
    sim.set_suction(True)
    assert sim.held_object is None
    sim.command_arm_velocities([0.0, -0.3, -0.3, 0.0])  # lower the cup
    for _ in range(20):
        sim.advance(0.05)
        if sim.held_object:
            break
    assert sim.held_object == "box"


def test_unknown_object_raises_key_error() -> None:
    sim = MujocoSim(World(), render=False)
    with pytest.raises(KeyError, match="nope"):
        sim.object_position("nope")
