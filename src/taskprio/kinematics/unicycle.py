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

from taskprio.validation import check_scalar, check_vector, short_repr

__all__ = [
    "angle_difference",
    "body_velocity",
    "integrate_unicycle",
    "wheel_speeds",
    "wrap_angle",
]


def wheel_speeds(v: float, w: float, radius: float, separation: float) -> tuple[float, float]:
    """Wheel angular speeds ``(left, right)`` in rad/s for forward speed ``v`` (m/s) and yaw
    rate ``w`` (rad/s, about z down).

    Plain float arithmetic (no checks): a huge input gives an infinite speed, which the robot
    interface refuses.
    """
    half = 0.5 * separation * w
    return (v + half) / radius, (v - half) / radius


def body_velocity(
    w_left: float, w_right: float, radius: float, separation: float
) -> tuple[float, float]:
    """Forward speed ``v`` (m/s) and yaw rate ``w`` (rad/s, z down) from wheel speeds
    (rad/s); the inverse of :func:`wheel_speeds` (plain float arithmetic, no checks)."""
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
        dt: time step, s (>= 0).
        method: ``"euler"`` is the report's eq. (25) (heading of the start of the step);
            ``"exact"`` follows the exact circular arc, which equals the limit of many small
            Euler steps.

    Returns:
        The new pose; ``theta`` is wrapped to ``(-pi, pi]``.

    Raises:
        ValueError: a non-finite or misshapen input, a negative ``dt``, an unknown method,
            or a result too large to represent (naming the inputs).
    """
    x, y, th = check_vector("pose [x, y, theta]", pose, 3, ("x", "y", "theta")).tolist()
    v = check_scalar("forward speed v", v)
    w = check_scalar("yaw rate w", w)
    dt = check_scalar("time step dt", dt)
    if dt < 0:
        raise ValueError(f"time step dt must be >= 0, got {dt}")
    return np.array(_integrate_unicycle(x, y, th, v, w, dt, method))


def _integrate_unicycle(
    x: float, y: float, th: float, v: float, w: float, dt: float, method: str
) -> tuple[float, float, float]:
    """:func:`integrate_unicycle` on checked floats; ``ValueError`` if the result overflows."""
    pose = (x, y, th)
    ds, dth = v * dt, w * dt  # distance along the path, turn
    if not (math.isfinite(ds) and math.isfinite(dth)):
        raise _overflow(pose, v, w, dt)
    if method == "euler":
        x += ds * math.cos(th)
        y += ds * math.sin(th)
    elif method == "exact":
        # The chord of the arc: length ds * sinc(dth / 2), heading th + dth / 2; the same as
        # v / w * (sin(th + dth) - sin(th)), ... without the division by a small w.
        half = 0.5 * dth
        chord = ds if abs(half) < 1e-9 else ds * (math.sin(half) / half)
        mid = th + half
        if not math.isfinite(mid):
            raise _overflow(pose, v, w, dt)
        x += chord * math.cos(mid)
        y += chord * math.sin(mid)
    else:
        raise ValueError(
            f"unknown integration method {short_repr(method)}; use 'euler' or 'exact'"
        )
    th += dth
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(th)):
        raise _overflow(pose, v, w, dt)
    return x, y, wrap_angle(th)


def _overflow(pose: tuple[float, float, float], v: float, w: float, dt: float) -> ValueError:
    return ValueError(
        f"unicycle step overflows: v={v!r} m/s, w={w!r} rad/s for dt={dt!r} s from pose "
        f"{short_repr(list(pose))} (values too large to compute with)"
    )


def wrap_angle(angle: float) -> float:
    """Wrap an angle to ``(-pi, pi]``, rad; ``ValueError`` for a non-finite angle."""
    if not math.isfinite(angle):
        raise ValueError(f"cannot wrap the non-finite angle {angle!r} rad")
    a = math.fmod(angle + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


def angle_difference(a: float, b: float) -> float:
    """``a - b`` wrapped to ``(-pi, pi]``, rad; finite for any finite angles (when ``a - b``
    overflows, both are wrapped first)."""
    d = a - b
    if not math.isfinite(d):
        d = wrap_angle(a) - wrap_angle(b)
    return wrap_angle(d)
