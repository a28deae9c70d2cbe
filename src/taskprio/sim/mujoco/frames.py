"""The one place where taskprio's NED frames meet MuJoCo's z-up frames.

taskprio's world frame is NED (x north, y east, z **down**) and its base frame ``R`` has
x forward, y right, z down. The MuJoCo scene is built z-up (x north, y **west**, z up) so
that MuJoCo's gravity, cameras and defaults work unchanged. The two frames share the x
axis and differ by a rotation of pi about it::

    (x, y, z)_mj = (x, -y, -z)_ned        yaw_mj = -yaw_ned

The same flip relates the MuJoCo base body frame (x forward, y left, z up) to ``R``.
Every public quantity of :class:`~taskprio.sim.mujoco.MujocoSim` is converted here.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "FLIP",
    "mat_mj_to_ned",
    "mat_ned_to_mj",
    "mj_to_ned",
    "ned_to_mj",
    "quat_yaw_mj",
    "yaw_mj_to_ned",
    "yaw_ned_to_mj",
]

#: The rotation (and its own inverse) between NED and MuJoCo's z-up frame.
FLIP = np.diag([1.0, -1.0, -1.0])


def ned_to_mj(p: np.ndarray | tuple[float, ...]) -> np.ndarray:
    """A point or vector from NED to MuJoCo coordinates, m: ``(x, -y, -z)``."""
    a = np.asarray(p, dtype=float)
    return a * np.array([1.0, -1.0, -1.0])


def mj_to_ned(p: np.ndarray | tuple[float, ...]) -> np.ndarray:
    """A point or vector from MuJoCo to NED coordinates, m (the same flip)."""
    return ned_to_mj(p)


def yaw_ned_to_mj(yaw: float) -> float:
    """A yaw about NED z (down) as a yaw about MuJoCo z (up), rad."""
    return -float(yaw)


def yaw_mj_to_ned(yaw: float) -> float:
    """A yaw about MuJoCo z (up) as a yaw about NED z (down), rad."""
    return -float(yaw)


def mat_mj_to_ned(R: np.ndarray) -> np.ndarray:
    """A rotation between two z-up (MuJoCo) frames as the same rotation between their
    NED-like counterparts: ``FLIP @ R @ FLIP``."""
    return FLIP @ np.asarray(R, dtype=float) @ FLIP


def mat_ned_to_mj(R: np.ndarray) -> np.ndarray:
    """Inverse of :func:`mat_mj_to_ned` (the same conjugation)."""
    return mat_mj_to_ned(R)


def quat_yaw_mj(yaw_mj: float) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` of a rotation by ``yaw_mj`` about MuJoCo z (up)."""
    return np.array([np.cos(yaw_mj / 2), 0.0, 0.0, np.sin(yaw_mj / 2)])
