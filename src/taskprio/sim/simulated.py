"""What every simulator of the robot shares: :class:`SimulatedRobot`.

Both simulators (:class:`~taskprio.sim.kinematic.KinematicSim` and
``taskprio.sim.mujoco.MujocoSim``) keep the held box the same way and report wheel angles
through the same encoder model (:mod:`taskprio.sim.odometry`); this base class holds that
once (the pump's state, ``suction_on``, is :class:`~taskprio.interface.RobotInterface`'s,
for the real robot too). How a box is picked, carried and released is each simulator's
own.
"""

from __future__ import annotations

import numpy as np

from taskprio.interface import RobotInterface
from taskprio.robots.params import TurtlebotParams
from taskprio.sim.odometry import EncoderModel
from taskprio.sim.world import World

__all__ = ["SimulatedRobot"]


class SimulatedRobot(RobotInterface):
    """A simulated robot in ``world``: ground truth is available (``is_simulated``).

    Subclasses set ``self._suction`` (the pump is on, see ``RobotInterface``) and
    ``self._held`` (the name of the box on the cup, or ``None``) in :meth:`set_suction` and
    while they simulate, and feed
    the true wheel angles to ``self._encoders`` (:meth:`EncoderModel.advance`) after every
    step.

    Args:
        world: the scene and the robot's start state (NED).
        params: robot parameters.
        max_wheel_speed, max_joint_speed: command limits, rad/s (see ``RobotInterface``).
    """

    is_simulated = True

    def __init__(self, world: World, params: TurtlebotParams, *,
                 max_wheel_speed: float = 20.0, max_joint_speed: float = 2.0) -> None:
        super().__init__(params, max_wheel_speed=max_wheel_speed,
                         max_joint_speed=max_joint_speed)
        self.world = world
        self._held: str | None = None
        self._encoders = EncoderModel(world)

    @property
    def held_object(self) -> str | None:
        """Name of the box attached to the cup, or ``None``."""
        return self._held

    def wheel_joint_positions(self) -> np.ndarray:
        """Wheel angles ``[left, right]``, rad (positive rolls forward; accumulated since the
        start), as the encoders report them: with the world's odometry error
        (:mod:`taskprio.sim.odometry`)."""
        return self._encoders.positions()
