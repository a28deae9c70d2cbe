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
from typing import NamedTuple

import numpy as np

from taskprio.validation import check_vector, short_repr

__all__ = ["DHChain", "JointFrames", "dh_transform"]


class JointFrames(NamedTuple):
    """Joint axes ``z_{i-1}``, joint origins ``O_{i-1}`` and the last origin ``O_n``."""

    axes: list[tuple[float, float, float]]
    origins: list[tuple[float, float, float]]
    last_origin: tuple[float, float, float]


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
                raise ValueError(f"DH column {name!r} must be finite, got {short_repr(values)}")
        object.__setattr__(self, "_cos_alpha", tuple(math.cos(a) for a in self.alpha))
        object.__setattr__(self, "_sin_alpha", tuple(math.sin(a) for a in self.alpha))

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.revolute)

    def transforms(
        self, joints: Sequence[float] | np.ndarray, base: np.ndarray | None = None
    ) -> list[np.ndarray]:
        """Frames ``T_0 .. T_n`` in the base frame (``T_0 = base``, identity by default).

        ``ValueError`` for joints that are not ``n`` finite numbers or a base that is not a
        finite 4 x 4 matrix.
        """
        q = check_vector("joint values", joints, self.n)
        T = np.eye(4) if base is None else _check_base(base)
        frames = [T]
        for i in range(self.n):
            if self.revolute[i]:
                link = dh_transform(self.d[i], self.theta[i] + q[i], self.a[i], self.alpha[i])
            else:
                link = dh_transform(self.d[i] + q[i], self.theta[i], self.a[i], self.alpha[i])
            T = T @ link
            frames.append(T)
        return frames

    def forward(
        self, joints: Sequence[float] | np.ndarray, base: np.ndarray | None = None
    ) -> np.ndarray:
        """Pose ``T_n`` of the last frame, 4 x 4."""
        return self.transforms(joints, base)[-1]

    def jacobian(
        self,
        joints: Sequence[float] | np.ndarray,
        base: np.ndarray | Sequence[Sequence[float]] | None = None,
        point: Sequence[float] | np.ndarray | None = None,
    ) -> np.ndarray:
        """Geometric Jacobian (Algorithm 1), 6 x n, rows ``[linear; angular]``.

        Column ``i`` is ``[z_{i-1} x (p - O_{i-1}); z_{i-1}]`` for a revolute joint and
        ``[z_{i-1}; 0]`` for a prismatic one.

        Args:
            joints: joint variables.
            base: pose of frame 0 in the reference frame (identity by default).
            point: the point ``p`` whose velocity the linear rows give, in the reference
                frame; default ``O_n``, the origin of the last frame.
        """
        return np.array(self.jacobian_columns(joints, base, point)).reshape(self.n, 6).T

    def joint_frames(
        self,
        joints: Sequence[float] | np.ndarray,
        base: np.ndarray | Sequence[Sequence[float]] | None = None,
    ) -> JointFrames:
        """Axes ``z_{i-1}`` and origins ``O_{i-1}`` of every joint, and ``O_n``, as floats.

        The recursion runs on Python floats: for the short chain of a mobile base this is
        several times faster than composing 4 x 4 numpy matrices.
        """
        q = check_vector("joint values", joints, self.n).tolist()
        return self._joint_frames(q, None if base is None else _check_base(base))

    def _joint_frames(
        self, joints: Sequence[float], base: np.ndarray | Sequence[Sequence[float]] | None
    ) -> JointFrames:
        """:meth:`joint_frames` without the checks (joints and base already checked)."""
        n = self.n
        if base is None:
            r00, r01, r02 = 1.0, 0.0, 0.0
            r10, r11, r12 = 0.0, 1.0, 0.0
            r20, r21, r22 = 0.0, 0.0, 1.0
            ox = oy = oz = 0.0
        else:
            rows = base.tolist() if isinstance(base, np.ndarray) else base
            (r00, r01, r02, ox), (r10, r11, r12, oy), (r20, r21, r22, oz) = rows[:3]
        axes: list[tuple[float, float, float]] = []
        origins: list[tuple[float, float, float]] = []
        for i in range(n):
            axes.append((r02, r12, r22))
            origins.append((ox, oy, oz))
            qi = float(joints[i])
            if self.revolute[i]:
                theta, d = self.theta[i] + qi, self.d[i]
            else:
                theta, d = self.theta[i], self.d[i] + qi
            ct, st = math.cos(theta), math.sin(theta)
            ca, sa = self._cos_alpha[i], self._sin_alpha[i]
            a = self.a[i]
            # Translation a*ct, a*st, d and rotation columns of Rz(theta) Tz(d) Tx(a) Rx(alpha).
            tx, ty = a * ct, a * st
            ox, oy, oz = (
                ox + r00 * tx + r01 * ty + r02 * d,
                oy + r10 * tx + r11 * ty + r12 * d,
                oz + r20 * tx + r21 * ty + r22 * d,
            )
            b0, b1 = -st * ca, ct * ca
            c0, c1 = st * sa, -ct * sa
            r00, r01, r02 = (
                r00 * ct + r01 * st,
                r00 * b0 + r01 * b1 + r02 * sa,
                r00 * c0 + r01 * c1 + r02 * ca,
            )
            r10, r11, r12 = (
                r10 * ct + r11 * st,
                r10 * b0 + r11 * b1 + r12 * sa,
                r10 * c0 + r11 * c1 + r12 * ca,
            )
            r20, r21, r22 = (
                r20 * ct + r21 * st,
                r20 * b0 + r21 * b1 + r22 * sa,
                r20 * c0 + r21 * c1 + r22 * ca,
            )
        return JointFrames(axes, origins, (ox, oy, oz))

    def jacobian_columns(
        self,
        joints: Sequence[float] | np.ndarray,
        base: np.ndarray | Sequence[Sequence[float]] | None = None,
        point: Sequence[float] | np.ndarray | None = None,
        frames: JointFrames | None = None,
    ) -> list[tuple[float, float, float, float, float, float]]:
        """The columns of :meth:`jacobian` as tuples of 6 floats; ``frames`` (from
        :meth:`joint_frames` for the same joints and base) skips the recursion."""
        if frames is None:
            frames = self.joint_frames(joints, base)
        xyz = None if point is None else check_vector("point p", point, 3).tolist()
        return self._columns(frames, xyz)

    def _columns(
        self, frames: JointFrames, point: Sequence[float] | None
    ) -> list[tuple[float, float, float, float, float, float]]:
        """:meth:`jacobian_columns` from known frames, for a point given as 3 floats (no
        checks)."""
        axes, origins, o_n = frames
        px, py, pz = o_n if point is None else point
        columns = []
        for i in range(self.n):
            zx, zy, zz = axes[i]
            if self.revolute[i]:
                rx, ry, rz = px - origins[i][0], py - origins[i][1], pz - origins[i][2]
                columns.append(
                    (zy * rz - zz * ry, zz * rx - zx * rz, zx * ry - zy * rx, zx, zy, zz)
                )
            else:
                columns.append((zx, zy, zz, 0.0, 0.0, 0.0))
        return columns


def _check_base(base: object) -> np.ndarray:
    """A base pose as a finite 4 x 4 float array, or ``ValueError``."""
    try:
        arr = np.asarray(base, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"base pose must be a 4 x 4 matrix, got {short_repr(base)}") from exc
    if arr.shape != (4, 4):
        raise ValueError(f"base pose must be a 4 x 4 matrix, got shape {arr.shape}: "
                         f"{short_repr(base)}")
    check_vector("base pose", arr.reshape(16), 16)
    return arr
