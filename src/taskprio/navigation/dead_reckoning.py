"""Dead reckoning of the Kobuki base from its wheel joint states (Task G of the report).

The wheel angle increments over the elapsed time give the forward speed ``v`` and the yaw
rate ``w`` (differential drive, :func:`~taskprio.kinematics.unicycle.body_velocity`), and
the pose is integrated with the report's eq. (25)::

    x_k     = x_{k-1} + v cos(theta_{k-1}) dt
    y_k     = y_{k-1} + v sin(theta_{k-1}) dt
    theta_k = theta_{k-1} + w dt

(``method="euler"``) or along the exact circular arc of constant ``(v, w)``
(``method="exact"``), which is exact whenever the wheel speeds were constant between two
updates.

Frames: world NED (x north, y east, z down); ``theta`` about z down, positive turns right.
Wheel angles are ``[left, right]`` in rad, positive rolling the robot forward.
"""

from __future__ import annotations

import math

import numpy as np

from taskprio.kinematics.unicycle import (
    _integrate_unicycle,
    body_velocity,
    wrap_angle,
)
from taskprio.navigation.estimator import StateEstimator
from taskprio.robots.params import TURTLEBOT, TurtlebotParams

__all__ = ["DeadReckoning"]

_METHODS = ("euler", "exact")


class DeadReckoning(StateEstimator):
    """Integrates the base pose from wheel encoder readings (a
    :class:`~taskprio.navigation.estimator.StateEstimator`).

    Args:
        params: robot parameters (wheel radius and separation, m).
        initial_pose: ``(x, y, theta)`` at the first update (m, m, rad; NED).
        method: ``"euler"`` (eq. 25 of the report) or ``"exact"`` (circular arc).

    The first :meth:`update` only stores the wheel angles and the time; later ones integrate
    the increments. An update whose time is not after the last accepted one is ignored.
    """

    def __init__(
        self,
        params: TurtlebotParams = TURTLEBOT,
        initial_pose: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 0.0),
        method: str = "euler",
    ) -> None:
        if method not in _METHODS:
            raise ValueError(f"unknown integration method {method!r}; use one of {_METHODS}")
        if not (params.wheel_radius > 0 and params.wheel_separation > 0):
            raise ValueError(
                f"wheel radius and separation must be positive, got "
                f"{params.wheel_radius}, {params.wheel_separation}"
            )
        self.params = params
        self.method = method
        self.reset(initial_pose)

    # ------------------------------------------------------------------ state
    # The state is kept in Python floats (every control tick reads and writes it: numpy's
    # per-call overhead on 2- and 3-element arrays cost more than the arithmetic).
    @property
    def pose(self) -> np.ndarray:
        """Estimated pose ``[x, y, theta]`` (m, m, rad in (-pi, pi]; world NED)."""
        return np.array(self._pose)

    @property
    def velocity(self) -> np.ndarray:
        """Last estimated ``[v, w]``: forward speed m/s, yaw rate rad/s (about z down)."""
        return np.array(self._velocity)

    @property
    def time(self) -> float | None:
        """Time of the last accepted update, s (``None`` before the first one)."""
        return self._last_time

    @property
    def initialised(self) -> bool:
        """Whether a first reading has been stored."""
        return self._last_time is not None

    def reset(self, pose: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 0.0)) -> None:
        """Restart from ``pose``; the next :meth:`update` initialises again."""
        x, y, th = _check_pose(pose).tolist()
        self._pose: tuple[float, float, float] = (x, y, th)
        self._velocity: tuple[float, float] = (0.0, 0.0)
        self._last_wheels: tuple[float, float] | None = None
        self._last_time: float | None = None

    # ------------------------------------------------------------------ update
    def update(self, wheel_positions: object, time: float) -> np.ndarray:
        """Integrate the wheel readings ``[left, right]`` (rad) taken at ``time`` (s).

        Returns:
            The estimated pose ``[x, y, theta]`` after this update (a copy).

        Raises:
            ValueError: if ``wheel_positions`` is not two finite numbers or ``time`` is not
                finite.
        """
        if (type(wheel_positions) is np.ndarray and wheel_positions.dtype == np.float64
                and wheel_positions.shape == (2,) and type(time) is float):
            left, right = wheel_positions.tolist()  # every control tick: no more checks
            if not (math.isfinite(left) and math.isfinite(right) and math.isfinite(time)):
                if not math.isfinite(time):
                    raise ValueError(f"time must be finite, got {time!r}")
                raise ValueError(f"wheel_positions must be finite, got {[left, right]}")
            return self._advance(left, right, time)
        try:
            wheels = np.array(wheel_positions, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise ValueError(
                f"wheel_positions must be two numbers [left, right], got {wheel_positions!r}"
            ) from exc
        if wheels.shape != (2,):
            raise ValueError(
                f"wheel_positions must have 2 values [left, right], got {wheels.size}: "
                f"{wheel_positions!r}"
            )
        if not np.all(np.isfinite(wheels)):
            raise ValueError(f"wheel_positions must be finite, got {wheels.tolist()}")
        try:
            t = float(time)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"time must be a number, got {time!r}") from exc
        if not math.isfinite(t):
            raise ValueError(f"time must be finite, got {time!r}")
        left, right = wheels.tolist()
        return self._advance(left, right, t)

    def _advance(self, left: float, right: float, t: float) -> np.ndarray:
        """Integrate checked finite wheel angles (rad) read at ``t`` (s); the pose after."""
        last = self._last_wheels
        if self._last_time is None or last is None:
            self._last_wheels, self._last_time = (left, right), t
            return np.array(self._pose)
        dt = t - self._last_time
        if dt <= 0.0:
            return np.array(self._pose)
        p = self.params
        v, w = body_velocity((left - last[0]) / dt, (right - last[1]) / dt,
                             p.wheel_radius, p.wheel_separation)
        x, y, th = self._pose
        self._pose = _integrate_unicycle(x, y, th, v, w, dt, self.method)
        self._velocity = (v, w)
        self._last_wheels, self._last_time = (left, right), t
        return np.array(self._pose)

def _check_pose(pose: object) -> np.ndarray:
    """``pose`` as a float array ``[x, y, theta]`` with theta in (-pi, pi]."""
    try:
        arr = np.array(pose, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"pose must be 3 finite numbers (x, y, theta), got {pose!r}") from exc
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"pose must be 3 finite numbers (x, y, theta), got {pose!r}")
    if not -math.pi < arr[2] <= math.pi:  # wrap only when needed (wrapping rounds)
        arr[2] = wrap_angle(float(arr[2]))
    return arr
