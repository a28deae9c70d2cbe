"""Helpers shared by the tests: random configurations, finite differences."""

from __future__ import annotations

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
