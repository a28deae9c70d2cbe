"""The one interface of base state estimation: dead reckoning or SLAM.

A mission reads the base pose only through a :class:`StateEstimator`:
:class:`~taskprio.navigation.DeadReckoning` (wheel odometry, tasks D-H) and
``taskprio.missions.slam_estimator.SlamEstimator`` (odometry + pose-graph SLAM, mission I)
both implement it, so the mission context uses either without knowing which.

Frames: world NED (x north, y east, z down); ``theta`` about z down. Wheel angles are
``[left, right]`` in rad.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["StateEstimator"]


@runtime_checkable
class StateEstimator(Protocol):
    """Estimates the base pose from the wheel joint states (and whatever else it reads)."""

    @property
    def pose(self) -> np.ndarray:
        """Estimated base pose ``[x, y, theta]`` (m, m, rad; world NED), a copy."""
        ...

    @property
    def velocity(self) -> np.ndarray:
        """Estimated ``[v, w]``: forward speed m/s, yaw rate rad/s."""
        ...

    @property
    def time(self) -> float | None:
        """Time of the last accepted update, s (``None`` before the first)."""
        ...

    @property
    def initialised(self) -> bool:
        """Whether a first reading has been stored."""
        ...

    def update(self, wheel_positions: object, time: float) -> np.ndarray:
        """Take the wheel readings ``[left, right]`` (rad) at ``time`` (s); returns the
        pose after the update."""
        ...
