"""Denavit-Hartenberg kinematics and the recursive Jacobian of the report's Algorithm 1.

Works for any serial chain of revolute and prismatic joints. Each link ``i`` is described
by ``(d_i, theta_i, a_i, alpha_i)`` with the classic convention
``T_i^{i-1} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``; the joint variable adds to
``theta_i`` for a revolute joint and to ``d_i`` for a prismatic one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["DHChain", "dh_transform"]


def dh_transform(d: float, theta: float, a: float, alpha: float) -> np.ndarray:
    """The 4 x 4 transform ``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` of one DH link."""
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


@dataclass(frozen=True)
class DHChain:
    """A serial chain given by its DH table.

    Attributes:
        d, theta, a, alpha: the DH table (m and rad); the joint variables add to ``theta``
            (revolute) or ``d`` (prismatic).
        revolute: ``rho_i`` of Algorithm 1, True for a revolute joint, False for prismatic.
    """

    d: tuple[float, ...]
    theta: tuple[float, ...]
    a: tuple[float, ...]
    alpha: tuple[float, ...]
    revolute: tuple[bool, ...]

    def __post_init__(self) -> None:
        n = len(self.revolute)
        for name in ("d", "theta", "a", "alpha"):
            values = getattr(self, name)
            if len(values) != n:
                raise ValueError(
                    f"DH column {name!r} has {len(values)} entries, the chain has {n} joints"
                )
            if not all(math.isfinite(v) for v in values):
                raise ValueError(f"DH column {name!r} must be finite, got {values}")

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.revolute)

    def transforms(
        self, joints: Sequence[float] | np.ndarray, base: np.ndarray | None = None
    ) -> list[np.ndarray]:
        """Frames ``T_0 .. T_n`` in the base frame (``T_0 = base``, identity by default)."""
        q = np.asarray(joints, dtype=float)
        if q.shape != (self.n,):
            raise ValueError(f"expected {self.n} joint values, got shape {q.shape}")
        T = np.eye(4) if base is None else np.asarray(base, dtype=float)
        frames = [T]
        for i in range(self.n):
            if self.revolute[i]:
                link = dh_transform(self.d[i], self.theta[i] + q[i], self.a[i], self.alpha[i])
            else:
                link = dh_transform(self.d[i] + q[i], self.theta[i], self.a[i], self.alpha[i])
            T = T @ link
            frames.append(T)
        return frames

    def forward(self, joints: Sequence[float] | np.ndarray, base: np.ndarray | None = None
                ) -> np.ndarray:
        """Pose ``T_n`` of the last frame, 4 x 4."""
        return self.transforms(joints, base)[-1]

    def jacobian(
        self,
        joints: Sequence[float] | np.ndarray,
        base: np.ndarray | None = None,
        point: np.ndarray | None = None,
    ) -> np.ndarray:
        """Geometric Jacobian (Algorithm 1), 6 x n, rows ``[linear; angular]``.

        Args:
            joints: joint variables.
            base: pose of frame 0 in the reference frame (identity by default).
            point: the point whose velocity the linear rows give, in the reference frame;
                default ``O_n``, the origin of the last frame.
        """
        frames = self.transforms(joints, base)
        o_n = frames[-1][:3, 3] if point is None else np.asarray(point, dtype=float)
        J = np.zeros((6, self.n))
        for i in range(self.n):
            z = frames[i][:3, 2]
            if self.revolute[i]:
                J[:3, i] = np.cross(z, o_n - frames[i][:3, 3])
                J[3:, i] = z
            else:
                J[:3, i] = z
        return J
