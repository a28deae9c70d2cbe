"""Set-based obstacle-avoidance task, report eq. (19)-(23) with the thresholds corrected."""

from __future__ import annotations

import math

import numpy as np

from taskprio.configuration import Configuration
from taskprio.tasks.task import Task, frozen
from taskprio.validation import check_scalar, check_vector, short_repr

__all__ = ["ObstacleTask"]

_ONE = np.ones(1)
_ONE.flags.writeable = False


class ObstacleTask(Task):
    """Keep a point of the robot (``"base"`` centre or ``"ee"``) outside a sphere or a
    vertical cylinder of radius ``activation_radius`` around ``centre``.

    Task variable: the distance ``d = |p - P|`` (for a cylinder, measured in the x-y plane).
    It switches on when ``d <= activation_radius`` and off when ``d >= release_radius``
    (``release_radius > activation_radius``; correction 3 of ``docs/reference.md``). While
    active the desired ``d_dot`` is ``gain`` (m/s): the point is pushed straight away from the
    obstacle along ``n = (p - P) / d``. The Jacobian is ``n^T J_p`` (1 x nv), the
    one-dimensional form of Cieslak et al. (2020), which leaves motion tangent to the obstacle
    to the lower-priority tasks.

    Args:
        centre: obstacle centre ``P`` (m, reference frame of the robot; z ignored for a
            cylinder).
        activation_radius, release_radius: ``r_alpha`` and ``r_delta``, m.
        point: ``"base"`` or ``"ee"``.
        shape: ``"sphere"`` or ``"cylinder"``.
        gain: speed at which the point is pushed away, m/s.
    """

    dim = 1
    set_based = True

    def __init__(
        self,
        centre: np.ndarray,
        activation_radius: float,
        release_radius: float,
        point: str = "base",
        shape: str = "cylinder",
        gain: float = 0.3,
        name: str | None = None,
    ) -> None:
        super().__init__(gain, None, name or f"Obstacle[{point}]")
        if shape not in ("sphere", "cylinder"):
            raise ValueError(
                f"{self.name}: shape must be 'sphere' or 'cylinder', got {short_repr(shape)}"
            )
        self.shape = shape
        self.point = point
        self.centre = centre  # type: ignore[assignment]
        r_a = check_scalar(f"{self.name}: activation radius", activation_radius)
        r_d = check_scalar(f"{self.name}: release radius", release_radius)
        if r_a <= 0:
            raise ValueError(f"{self.name}: activation radius must be > 0, got {r_a}")
        if r_d <= r_a:
            raise ValueError(
                f"{self.name}: release radius {r_d} must be larger than the activation radius "
                f"{r_a} (otherwise the task chatters)"
            )
        self.activation_radius, self.release_radius = r_a, r_d
        self.activation = 0.0

    @property
    def centre(self) -> np.ndarray:
        """Obstacle centre, m."""
        return self._centre

    @centre.setter
    def centre(self, value: np.ndarray) -> None:
        self._centre = frozen(check_vector(f"{self.name}: centre", value, 3).copy())
        self._centre_xyz = tuple(self._centre.tolist())

    def _offset(self, configuration: Configuration) -> tuple[float, float, float]:
        """``p - P`` (z zeroed for a cylinder), as floats."""
        px, py, pz = configuration.point_position(self.point).tolist()
        cx, cy, cz = self._centre_xyz
        return (px - cx, py - cy, 0.0 if self.shape == "cylinder" else pz - cz)

    def distance(self, configuration: Configuration) -> float:
        """Distance of the point from the obstacle centre (x-y only for a cylinder), m."""
        return math.hypot(*self._offset(configuration))

    def compute_activation(self, configuration: Configuration) -> float:
        d = self.distance(configuration)
        if self.activation == 0.0 and d <= self.activation_radius:
            self.activation = 1.0
        elif self.activation != 0.0 and d >= self.release_radius:
            self.activation = 0.0
        return self.activation

    def compute_error(self, configuration: Configuration) -> np.ndarray:
        return _ONE

    def compute_jacobian(self, configuration: Configuration) -> np.ndarray:
        dx, dy, dz = self._offset(configuration)
        d = math.hypot(dx, dy, dz)  # no overflow of the squares
        # At the very centre any direction is "away": take the world x axis.
        n = np.array([dx / d, dy / d, dz / d]) if d > 1e-9 else np.array([1.0, 0.0, 0.0])
        return (n @ configuration.point_jacobian(self.point)).reshape(1, -1)

    def reset(self) -> None:
        self.activation = 0.0
