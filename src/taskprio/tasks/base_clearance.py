"""Set-based clearance of the base's footprint from obstacle points (walls, boxes)."""

from __future__ import annotations

import math

import numpy as np

from taskprio.configuration import Configuration
from taskprio.tasks.task import Task, frozen
from taskprio.validation import check_scalar, short_repr

__all__ = ["BaseClearanceTask"]


class BaseClearanceTask(Task):
    """Keep the base's footprint at least ``minimum_distance`` from obstacle points.

    The footprint is a set of discs fixed to the base frame ``R`` (``circles``, rows
    ``(x, y, radius)``, m; the Turtlebot's are
    :attr:`~taskprio.robots.params.TurtlebotParams.footprint_circles`: the body and two
    discs over the platform behind it). The obstacles are points in the world x-y plane
    (:attr:`points`, ``n x 2``, m: a lidar scan and the rims of known boxes), assigned by the
    caller before each step, in the frame of the configuration's base pose.

    One row per disc ``k``: the task variable is the disc's clearance
    ``d_k = |c_k(q) - p_k| - r_k`` from its nearest point ``p_k``, whose Jacobian is
    ``n_k^T J_{c_k}`` (``n_k`` the unit vector from ``p_k`` to the disc centre; only the
    base columns ``v`` and ``w`` are non-zero). The task switches on when the least
    clearance ``d = min_k d_k`` drops to ``minimum_distance + activation`` and off when it
    is back to ``minimum_distance + release`` (hysteresis, as the other set-based tasks).
    While it is on, every disc closer than ``minimum_distance + release`` is pushed away:
    its desired ``d_k_dot`` is ``gain * |J_k|``, so the base spends a speed of ``gain``
    (in ``(v, w)``) on each push, whatever the angle to the obstacle. A row whose Jacobian
    is shorter than ``min_jacobian`` (a wall the base drives along: it comes closer only
    slowly) is left out until the disc is within half the activation margin of
    ``minimum_distance``, so the base may still move parallel to a wall; the other rows are
    zero. At the highest
    priority the lower tasks (the cup's target) then act only where they do not bring a
    near disc closer: the cup target yields, the base stays off the wall.

    Args:
        circles: the footprint's discs in ``R``, ``m x 3`` (m).
        minimum_distance: the least clearance kept, m (>= 0).
        activation, release: margins above ``minimum_distance`` where the task switches on
            and off, m (``0 <= activation < release``).
        gain: base speed of the push away, m/s (>= 0).
        min_jacobian: rows with ``|J_k|`` below this are left out above
            ``minimum_distance + activation / 2`` (>= 0).
        points: initial obstacle points, ``n x 2`` (default none: the task stays off).
        name: label in logs; default ``"base_clearance"``.
    """

    set_based = True

    def __init__(
        self,
        circles: np.ndarray,
        minimum_distance: float = 0.03,
        activation: float = 0.015,
        release: float = 0.03,
        gain: float = 0.05,
        min_jacobian: float = 0.2,
        points: np.ndarray | None = None,
        name: str | None = None,
    ) -> None:
        label = name or "base_clearance"
        arr = np.array(circles, dtype=float) if np.ndim(circles) else np.zeros(0)
        if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] == 0:
            raise ValueError(f"{label}: circles must be an m x 3 array of (x, y, radius) rows, "
                             f"got {short_repr(circles)}")
        if not np.all(np.isfinite(arr)) or np.any(arr[:, 2] < 0):
            raise ValueError(f"{label}: circles must be finite with radii >= 0, got "
                             f"{short_repr(arr)}")
        self.dim = arr.shape[0]
        super().__init__(gain, None, label)
        self.circles = frozen(arr)
        checks = (("minimum distance", minimum_distance), ("activation margin", activation),
                  ("release margin", release), ("min_jacobian", min_jacobian))
        d_min, act, rel, j_min = (check_scalar(f"{self.name}: {w}", v) for w, v in checks)
        for what, value in zip(("minimum distance", "activation margin", "min_jacobian"),
                               (d_min, act, j_min), strict=True):
            if value < 0:
                raise ValueError(f"{self.name}: {what} must be >= 0, got {value!r}")
        if rel <= act:
            raise ValueError(f"{self.name}: release margin {rel!r} must be larger than the "
                             f"activation margin {act!r} (otherwise the task chatters)")
        self.minimum_distance, self.activation_margin = d_min, act
        self.release_margin, self.min_jacobian = rel, j_min
        self.points = np.zeros((0, 2)) if points is None else points  # type: ignore[assignment]
        self.activation = 0.0

    # ------------------------------------------------------------- obstacles
    @property
    def points(self) -> np.ndarray:
        """Obstacle points in the world x-y plane, ``n x 2``, m (read-only)."""
        return self._points

    @points.setter
    def points(self, value: np.ndarray) -> None:
        arr = np.array(value, dtype=float)
        if arr.size == 0:
            arr = np.zeros((0, 2))
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise ValueError(f"{self.name}: points must be an n x 2 array (world x, y; m), "
                             f"got shape {arr.shape}: {short_repr(value)}")
        if not np.all(np.isfinite(arr)):
            bad = arr[~np.all(np.isfinite(arr), axis=1)]
            raise ValueError(f"{self.name}: points must be finite, got {short_repr(bad)}")
        self._points = frozen(arr)
        self._near: tuple[tuple[float, float, float], np.ndarray, np.ndarray] | None = None

    # ------------------------------------------------------------- geometry
    def _nearest(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        """``(clearances d_k (m,), Jacobian rows n_k^T J_ck in (v, w), m x 2)`` at the
        configuration's base pose (cached for that pose and these points)."""
        robot = configuration.robot
        if not getattr(robot, "has_base", False):
            raise ValueError(f"{self.name}: needs a robot with a mobile base, got "
                             f"{type(robot).__name__}")
        x, y, th = configuration.q_list[:3]
        key = (x, y, th)
        near = self._near
        if near is not None and near[0] == key:
            return near[1], near[2]
        m = self.dim
        c, s = math.cos(th), math.sin(th)
        cx, cy, r = self.circles[:, 0], self.circles[:, 1], self.circles[:, 2]
        centres = np.column_stack([x + c * cx - s * cy, y + s * cx + c * cy])
        rows = np.zeros((m, 2))
        if len(self._points) == 0:
            dist = np.full(m, math.inf)
        else:
            diff = centres[:, None, :] - self._points[None, :, :]  # m x n x 2
            d2 = np.einsum("ijk,ijk->ij", diff, diff)
            j = np.argmin(d2, axis=1)
            gap = diff[np.arange(m), j]  # m x 2: nearest point to disc centre
            norm = np.sqrt(d2[np.arange(m), j])
            dist = norm - r
            # Away from the nearest point; at the point itself, away from the base centre
            # (or backwards along the heading for the body disc).
            away = np.column_stack([-c * np.ones(m), -s * np.ones(m)])
            offset = centres - np.array([x, y])
            olen = np.hypot(offset[:, 0], offset[:, 1])
            has_offset = olen > 1e-9
            away[has_offset] = offset[has_offset] / olen[has_offset, None]
            ok = norm > 1e-12
            n = np.where(ok[:, None], gap / np.where(ok, norm, 1.0)[:, None], away)
            # d c_k / dv = heading, d c_k / dw = d R(theta) / d theta @ (cx, cy)
            rows[:, 0] = n[:, 0] * c + n[:, 1] * s
            rows[:, 1] = n[:, 0] * (-s * cx - c * cy) + n[:, 1] * (c * cx - s * cy)
        self._near = (key, dist, rows)
        return dist, rows

    def clearances(self, configuration: Configuration) -> np.ndarray:
        """Each disc's clearance from its nearest obstacle point, m (``inf`` without points;
        negative: the point is inside the disc)."""
        return self._nearest(configuration)[0].copy()

    def distance(self, configuration: Configuration) -> float:
        """The footprint's least clearance from the obstacle points, m (``inf`` without
        points)."""
        return float(np.min(self._nearest(configuration)[0]))

    def _pushed(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        """``(rows in use (bool, m), Jacobian rows in (v, w))``: discs closer than the
        release distance whose row is long enough (or that are within half the activation
        margin of the minimum)."""
        dist, rows = self._nearest(configuration)
        length = np.hypot(rows[:, 0], rows[:, 1])
        used = (dist < self.minimum_distance + self.release_margin) & (
            (length >= self.min_jacobian)
            | (dist < self.minimum_distance + 0.5 * self.activation_margin))
        return used & (length > 0.0), rows

    # ------------------------------------------------------------- the task
    def compute_activation(self, configuration: Configuration) -> float:
        d = self.distance(configuration)
        if self.activation == 0.0 and d <= self.minimum_distance + self.activation_margin:
            self.activation = 1.0
        elif self.activation != 0.0 and d >= self.minimum_distance + self.release_margin:
            self.activation = 0.0
        return self.activation

    def compute_error(self, configuration: Configuration) -> np.ndarray:
        """``|J_k|`` for each pushed disc, 0 for the others (the desired ``d_k_dot`` is
        ``gain`` times this)."""
        used, rows = self._pushed(configuration)
        return np.where(used, np.hypot(rows[:, 0], rows[:, 1]), 0.0)

    def compute_jacobian(self, configuration: Configuration) -> np.ndarray:
        """``m x nv``: the pushed discs' ``n_k^T J_ck`` (base columns ``v``, ``w``), zero
        rows for the others."""
        used, rows = self._pushed(configuration)
        J = np.zeros((self.dim, configuration.robot.nv))
        J[:, :2] = np.where(used[:, None], rows, 0.0)
        return J

    def reset(self) -> None:
        self.activation = 0.0
