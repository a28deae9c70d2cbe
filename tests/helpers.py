"""Helpers shared by the tests: random configurations, finite differences."""

from __future__ import annotations

import math

import numpy as np


def random_arm(rng: np.random.Generator, n: int | None = None, margin: float = 0.0) -> np.ndarray:
    """Random arm joints within the limits (shrunk by ``margin``)."""
    lo = np.array([-np.pi / 2, -np.pi / 2, -np.pi / 2, -np.pi / 2]) + margin
    hi = np.array([np.pi / 2, 0.05, 0.05, np.pi / 2]) - margin
    size = (4,) if n is None else (n, 4)
    return rng.uniform(lo, hi, size=size)


def random_q(rng: np.random.Generator, n: int | None = None, margin: float = 0.0) -> np.ndarray:
    """Random whole-robot configurations: base anywhere in a 10 m square, any heading."""
    size = 1 if n is None else n
    base = np.column_stack([
        rng.uniform(-5, 5, size), rng.uniform(-5, 5, size), rng.uniform(-np.pi, np.pi, size)
    ])
    q = np.hstack([base, random_arm(rng, size, margin)])
    return q[0] if n is None else q


def fd_zeta(robot, f, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Finite-difference Jacobian of ``f(q)`` with respect to ``zeta``, by integrating the
    robot's own kinematics (the unicycle for the base) forward and backward by ``h``."""
    cols = []
    for i in range(robot.nv):
        e = np.zeros(robot.nv)
        e[i] = 1.0
        plus = f(robot.integrate(q, e, h))
        minus = f(robot.integrate(q, -e, h))
        cols.append((np.atleast_1d(plus) - np.atleast_1d(minus)) / (2 * h))
    return np.column_stack(cols)


def rectangle_walls_toml(width: float, height: float) -> str:
    """The ``[[walls]]`` tables of a room's outer walls, x in ``[0, width]`` and y in
    ``[0, height]`` (m), for scenario TOML written by a test."""
    corners = [(0.0, 0.0), (width, 0.0), (width, height), (0.0, height)]
    return "".join(f"[[walls]]\nstart = [{a[0]}, {a[1]}]\nend = [{b[0]}, {b[1]}]\n"
                   for a, b in zip(corners, corners[1:] + corners[:1], strict=True))


def box_toml(name: str, x: float, y: float, marker_id: int,
             marker_faces: tuple[str, ...] | None = None) -> str:
    """One ``[[boxes]]`` table of a mission I box (10 x 10 x 12 cm, a 7.5 cm marker; on
    the ``marker_faces`` given, else on all four sides) at ``(x, y)``, m."""
    faces = "" if marker_faces is None else (
        "marker_faces = [" + ", ".join(f'"{f}"' for f in marker_faces) + "]\n")
    return (f'[[boxes]]\nname = "{name}"\nposition = [{x}, {y}]\nsize = [0.10, 0.10, 0.12]\n'
            f"marker_id = {marker_id}\nmarker_size = 0.075\n{faces}")


#: Commands ``(v, w, four joint rates)`` for the ``command_zeta`` shortcut tests: within the
#: limits (the shortcut), zero, clipped, overflowing and not finite (refused).
COMMAND_ZETAS = [
    [0.1, 0.2, 0.3, -0.4, 0.5, -0.6],  # within the limits: the shortcut
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [1.5, 0.2, 0.3, -0.4, 0.5, -0.6],  # wheel speeds over the limit: clipped
    [0.1, 0.2, 3.0, -0.4, 0.5, -9.0],  # joint rates over the limit: clipped
    [1e300, 1e300, 0.0, 0.0, 0.0, 0.0],  # overflowing wheel speeds: refused
    [0.1, math.nan, 0.0, 0.0, 0.0, 0.0],  # not finite: refused
    [0.1, 0.2, math.inf, 0.0, 0.0, 0.0],
]
