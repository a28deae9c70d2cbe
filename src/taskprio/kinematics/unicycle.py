"""Differential-drive (unicycle) kinematics of the Kobuki base, world frame NED.

The yaw ``theta`` is measured about the world z axis, which points **down**: a positive
yaw rate turns the robot from north towards east, i.e. to its right. The left wheel sits
at ``y = -b/2`` in the base frame (y right), so turning right needs the left wheel faster::

    w_left  = (v + w * b / 2) / r
    w_right = (v - w * b / 2) / r

(``docs/reference.md`` also gives the z-up form, ``w_left = (v - w b/2) / r``, in which ``w``
is the yaw rate about an *upward* axis; both describe the same wheels.)
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["body_velocity", "integrate_unicycle", "wheel_speeds", "wrap_angle"]


def wheel_speeds(v: float, w: float, radius: float, separation: float) -> tuple[float, float]:
    """Wheel angular speeds ``(left, right)`` in rad/s for forward speed ``v`` (m/s) and yaw
    rate ``w`` (rad/s, about z down)."""
    half = 0.5 * separation * w
    return (v + half) / radius, (v - half) / radius


def body_velocity(
    w_left: float, w_right: float, radius: float, separation: float
) -> tuple[float, float]:
    """Forward speed ``v`` (m/s) and yaw rate ``w`` (rad/s, z down) from wheel speeds
    (rad/s); the inverse of :func:`wheel_speeds`."""
    v = 0.5 * radius * (w_left + w_right)
    w = radius * (w_left - w_right) / separation
    return v, w


def integrate_unicycle(
    pose: np.ndarray, v: float, w: float, dt: float, method: str = "euler"
) -> np.ndarray:
    """Advance the base pose ``[x, y, theta]`` by ``dt`` seconds at constant ``(v, w)``.

    Args:
        pose: ``[x, y, theta]`` in the world frame (m, m, rad).
        v: forward speed, m/s.
        w: yaw rate about z (down), rad/s.
        dt: time step, s.
        method: ``"euler"`` is the report's eq. (25) (heading of the start of the step);
            ``"exact"`` follows the exact circular arc, which equals the limit of many small
            Euler steps.

    Returns:
        The new pose; ``theta`` is wrapped to ``(-pi, pi]``.
    """
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    if method == "euler":
        x += v * math.cos(th) * dt
        y += v * math.sin(th) * dt
    elif method == "exact":
        dth = w * dt
        if abs(dth) < 1e-9:
            # Second-order expansion avoids 0/0 on straight lines.
            mid = th + 0.5 * dth
            x += v * dt * math.cos(mid)
            y += v * dt * math.sin(mid)
        else:
            x += v / w * (math.sin(th + dth) - math.sin(th))
            y += v / w * (math.cos(th) - math.cos(th + dth))
    else:
        raise ValueError(f"unknown integration method {method!r}; use 'euler' or 'exact'")
    th = wrap_angle(th + w * dt)
    return np.array([x, y, th])


def wrap_angle(angle: float) -> float:
    """Wrap an angle to ``(-pi, pi]``, rad."""
    a = math.fmod(angle + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi
