"""Simulators and the robot interface.

Everything a mission needs to talk to a robot: :class:`RobotInterface` and its errors, the
scene description (:class:`World` and its objects) and the simulators. The kinematic
simulator is always available; the MuJoCo one is imported lazily by :func:`make_sim`
(``kind="mujoco"``) so that importing :mod:`taskprio.sim` never needs MuJoCo.
"""

from __future__ import annotations

from taskprio.interface import (
    CameraInfo,
    CommandError,
    LaserScan,
    NotAvailableError,
    RobotFaultError,
    RobotInterface,
)
from taskprio.sim.kinematic import KinematicSim
from taskprio.sim.world import Box, CylinderObstacle, Wall, World

__all__ = [
    "SIM_KINDS",
    "Box",
    "CameraInfo",
    "CommandError",
    "CylinderObstacle",
    "KinematicSim",
    "LaserScan",
    "NotAvailableError",
    "RobotFaultError",
    "RobotInterface",
    "Wall",
    "World",
    "make_sim",
]

#: The simulator kinds :func:`make_sim` knows.
SIM_KINDS: tuple[str, ...] = ("kinematic", "mujoco")


def make_sim(kind: str, world: World, **kwargs: object) -> RobotInterface:
    """Build a simulator of ``kind`` for ``world``.

    Args:
        kind: ``"kinematic"`` (:class:`KinematicSim`) or ``"mujoco"``
            (``taskprio.sim.mujoco.MujocoSim``, imported only here).
        world: the scene (NED).
        **kwargs: passed on to the simulator's constructor.

    Raises:
        ValueError: for an unknown ``kind``, naming it and the choices.
    """
    if kind == "kinematic":
        return KinematicSim(world, **kwargs)  # type: ignore[arg-type]
    if kind == "mujoco":
        from taskprio.sim.mujoco import MujocoSim

        return MujocoSim(world, **kwargs)
    raise ValueError(f"unknown simulator kind {kind!r}; choose one of {list(SIM_KINDS)}")
