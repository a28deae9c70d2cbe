"""The base's footprint and its clearance from known objects (x-y plane, world NED, m).

The footprint is the Kobuki body (a disc of ``body_radius`` about the base centre) plus the
object platform behind it (a rectangle of ``platform_size`` at ``platform_x, platform_y`` in
the base frame ``R``): all from :mod:`taskprio.robots.params`. Known objects are discs
(:class:`Disc`: a box is the disc around its corners, a conservative bound).

Three questions a mission asks before moving the base:

* :meth:`Footprint.clearance`: how far is the footprint at a pose from the nearest object;
* :meth:`Footprint.turn_clear`: can the base turn in place here (the platform sweeps the
  circle of :attr:`Footprint.turn_radius`);
* :meth:`Footprint.drive_clear`: can it drive straight from one point to another (the body
  sweeps a corridor of ``2 body_radius``; the poses at both ends are checked whole).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from taskprio.robots.params import TURTLEBOT, TurtlebotParams

__all__ = ["Disc", "Footprint"]


@dataclass(frozen=True)
class Disc:
    """A known object seen from above: centre ``(x, y)`` (world, m) and radius (m)."""

    x: float
    y: float
    radius: float
    name: str = ""

    @classmethod
    def around_box(cls, x: float, y: float, size: Sequence[float], name: str = "") -> Disc:
        """The disc through the corners of a box of ``size`` (x, y edges, m) at ``(x, y)``."""
        return cls(float(x), float(y), 0.5 * math.hypot(size[0], size[1]), name)

    @property
    def centre(self) -> np.ndarray:
        return np.array([self.x, self.y])


class Footprint:
    """The base's footprint (body disc + platform rectangle) for clearance checks.

    Args:
        params: robot parameters (``body_radius``, ``platform_x``, ``platform_y``,
            ``platform_size``).
    """

    def __init__(self, params: TurtlebotParams = TURTLEBOT) -> None:
        self.body_radius = float(params.body_radius)
        hx, hy = 0.5 * params.platform_size[0], 0.5 * params.platform_size[1]
        px, py = params.platform_x, params.platform_y
        #: Platform corners in the base frame, m.
        self.platform_corners = np.array([[px - hx, py - hy], [px - hx, py + hy],
                                          [px + hx, py + hy], [px + hx, py - hy]])
        self.platform_centre = np.array([px, py])
        self.platform_half = np.array([hx, hy])
        self._circles = np.array(params.footprint_circles)
        #: Radius of the circle the footprint sweeps when the base turns in place, m.
        self.turn_radius = max(self.body_radius,
                               float(np.max(np.hypot(*self.platform_corners.T))))

    def circles(self) -> np.ndarray:
        """The footprint covered by discs, ``n x 3`` rows ``(x, y, radius)`` in the base
        frame, m (:attr:`~taskprio.robots.params.TurtlebotParams.footprint_circles`): the
        body disc, then two discs over the platform rectangle. A local controller checks
        these against obstacle points (the platform sticks out behind the body)."""
        return self._circles.copy()

    # ------------------------------------------------------------- distances
    def clearance(self, pose: Sequence[float], objects: Iterable[Disc]) -> float:
        """Smallest distance from the footprint at ``pose = (x, y, theta)`` to an object's
        disc (negative: overlap), m; ``inf`` without objects."""
        x, y, th = (float(v) for v in pose)
        c, s = math.cos(th), math.sin(th)
        best = math.inf
        for ob in objects:
            dx, dy = ob.x - x, ob.y - y
            body = math.hypot(dx, dy) - self.body_radius
            # The disc centre in the base frame, then its distance to the platform rectangle.
            lx, ly = c * dx + s * dy, -s * dx + c * dy
            qx = abs(lx - self.platform_centre[0]) - self.platform_half[0]
            qy = abs(ly - self.platform_centre[1]) - self.platform_half[1]
            outside = math.hypot(max(qx, 0.0), max(qy, 0.0))
            plat = (outside if outside > 0 else max(qx, qy))
            best = min(best, body - ob.radius, plat - ob.radius)
        return best

    def turn_clear(self, xy: Sequence[float], objects: Iterable[Disc],
                   margin: float = 0.0) -> bool:
        """Whether the base can turn in place at ``xy`` by any angle (the swept circle of
        :attr:`turn_radius` keeps ``margin`` from every object)."""
        x, y = float(xy[0]), float(xy[1])
        return all(math.hypot(ob.x - x, ob.y - y) - ob.radius - self.turn_radius >= margin
                   for ob in objects)

    def turn_sweep_clear(self, pose: Sequence[float], heading: float,
                         objects: Iterable[Disc], margin: float = 0.0,
                         step: float = 0.05, direction: int = 0) -> bool:
        """Whether turning in place from ``pose`` to ``heading`` keeps the footprint
        ``margin`` from every object (poses checked every ``step`` rad): the shorter way
        (``direction=0``), or with ``direction=+1`` (theta increasing) or ``-1``."""
        objects = list(objects)
        x, y, th = (float(v) for v in pose)
        delta = math.remainder(heading - th, 2 * math.pi)
        if direction > 0 and delta < 0:
            delta += 2 * math.pi
        elif direction < 0 and delta > 0:
            delta -= 2 * math.pi
        n = max(1, math.ceil(abs(delta) / step))
        return all(self.clearance((x, y, th + delta * k / n), objects) >= margin
                   for k in range(n + 1))

    def turn_direction(self, pose: Sequence[float], heading: float,
                       objects: Iterable[Disc], margin: float = 0.0) -> int:
        """A clear way to turn in place from ``pose`` to ``heading``: ``+1`` (theta
        increasing) or ``-1``, the shorter first; ``0`` when both sweep into an object."""
        objects = list(objects)
        delta = math.remainder(heading - float(pose[2]), 2 * math.pi)
        first = 1 if delta >= 0 else -1
        for d in (first, -first):
            if self.turn_sweep_clear(pose, heading, objects, margin, direction=d):
                return d
        return 0

    def drive_clear(self, start: Sequence[float], end: Sequence[float],
                    objects: Iterable[Disc], margin: float = 0.0, reverse: bool = False) -> bool:
        """Whether driving straight from ``start`` to ``end`` (x, y; facing along the segment,
        or against it with ``reverse``) keeps the footprint ``margin`` from every object."""
        a = np.asarray(start, dtype=float)[:2]
        b = np.asarray(end, dtype=float)[:2]
        d = b - a
        length = float(np.hypot(*d))
        heading = math.atan2(d[1], d[0]) if length > 1e-9 else 0.0
        if reverse:
            heading += math.pi
        objects = list(objects)
        for ob in objects:
            # The body's corridor: distance from the object centre to the segment.
            t = 0.0 if length < 1e-9 else min(1.0, max(0.0, float((ob.centre - a) @ d)
                                                        / (length * length)))
            closest = a + t * d
            if math.hypot(*(ob.centre - closest)) - ob.radius - self.body_radius < margin:
                return False
        n = max(1, math.ceil(length / 0.05))
        for k in range(n + 1):  # the platform, pose by pose
            p = a + d * k / n
            if self.clearance((p[0], p[1], heading), objects) < margin:
                return False
        return True
