"""Base class of every task of the task-priority controller."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from taskprio.configuration import Configuration
from taskprio.revision import bump

__all__ = ["TargetTask", "Task"]


class Task(ABC):
    """A task ``sigma(q)`` with its error, Jacobian, gain and activation.

    The controller asks a task for ``a * (feedforward + K @ error)`` (the desired task-space
    velocity, scaled by the activation ``a``) and its Jacobian ``J`` (``dim x nv``, the same
    columns as the robot's ``zeta``).

    Equality tasks are always active (``a = 1``). Set-based tasks (joint limits, obstacles)
    return ``a = 0`` while the robot is inside their safe set, and keep their activation
    state between steps (hysteresis).

    Args:
        gain: ``K``, a non-negative scalar or one value per task row (1/s).
        feedforward: optional desired task velocity added to ``K @ error`` (task units / s).
        name: label used in logs and records; defaults to the class name.
    """

    #: Number of rows of the task.
    dim: int = 1
    #: Whether the task is set-based (inequality) rather than an equality task.
    set_based: bool = False

    def __init__(
        self,
        gain: float | np.ndarray = 1.0,
        feedforward: np.ndarray | None = None,
        name: str | None = None,
    ) -> None:
        self.name = name or type(self).__name__
        self.gain = gain  # type: ignore[assignment]
        self.feedforward = feedforward  # type: ignore[assignment]
        self.activation = 1.0

    def __setattr__(self, name: str, value: object) -> None:
        object.__setattr__(self, name, value)
        if name[0] != "_":  # a parameter or the activation state changed
            bump()

    # ------------------------------------------------------------- parameters
    @property
    def gain(self) -> np.ndarray:
        """``K`` as one value per row, 1/s."""
        return self._gain

    @gain.setter
    def gain(self, value: float | np.ndarray) -> None:
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 0:
            arr = np.full(self.dim, float(arr))
        if arr.shape != (self.dim,):
            raise ValueError(
                f"{self.name}: gain must be a scalar or {self.dim} values, got {value!r}"
            )
        if not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise ValueError(f"{self.name}: gain must be finite and >= 0, got {value!r}")
        arr = arr.copy() if arr is value else arr
        arr.flags.writeable = False  # changed by assignment only (compiled steps see it)
        self._gain = arr

    @property
    def feedforward(self) -> np.ndarray | None:
        """Feed-forward task velocity, or ``None``."""
        return self._feedforward

    @feedforward.setter
    def feedforward(self, value: np.ndarray | None) -> None:
        self._feedforward = None if value is None else self._vector("feedforward", value)

    # ------------------------------------------------------------- the task
    @abstractmethod
    def compute_error(self, configuration: Configuration) -> np.ndarray:
        """Task error ``sigma_d - sigma(q)`` (or the set-based push direction), shape (dim,)."""

    @abstractmethod
    def compute_jacobian(self, configuration: Configuration) -> np.ndarray:
        """Task Jacobian, ``dim x nv``."""

    def compute_activation(self, configuration: Configuration) -> float:
        """Activation ``a`` for this step; equality tasks are always 1."""
        return 1.0

    def desired_velocity(self, error: np.ndarray) -> np.ndarray:
        """``feedforward + K @ error`` (before the activation is applied)."""
        xdot = self._gain * error
        if self._feedforward is not None:
            xdot = xdot + self._feedforward
        return xdot

    def reset(self) -> None:  # noqa: B027 - equality tasks keep no state
        """Forget any state kept between steps (set-based activation)."""

    # ------------------------------------------------------------- helpers
    def _vector(self, what: str, value: object, size: int | None = None) -> np.ndarray:
        size = self.dim if size is None else size
        try:
            arr = np.asarray(value, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{self.name}: {what} must be {size} numbers, got {value!r}") from exc
        if arr.shape != (size,):
            raise ValueError(f"{self.name}: {what} must have {size} values, got {value!r}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{self.name}: {what} must be finite, got {arr.tolist()}")
        arr = arr.copy()  # never a view of the caller's array
        arr.flags.writeable = False  # changed by assignment only (compiled steps see it)
        return arr

    def _scalar(self, what: str, value: object) -> float:
        try:
            f = float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{self.name}: {what} must be a number, got {value!r}") from exc
        if not math.isfinite(f):
            raise ValueError(f"{self.name}: {what} must be finite, got {value!r}")
        return f

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r})"


class TargetTask(Task):
    """An equality task that tracks a target; ``target`` is checked on every assignment,
    so a mission can move it at run time (a NaN or a wrong size raises ``ValueError``).

    Subclasses set :attr:`target_size` (0 for a scalar target) and :attr:`target_label`
    (how error messages name the target).
    """

    target_size: int = 0
    target_label: str = "target"

    def __init__(self, target: float | np.ndarray, gain: float | np.ndarray = 1.0,
                 feedforward: np.ndarray | None = None, name: str | None = None) -> None:
        super().__init__(gain, feedforward, name)
        self.target = target

    @property
    def target(self):  # type: ignore[no-untyped-def]
        """The desired value of the task variable (its units: see the task)."""
        return self._target

    @target.setter
    def target(self, value: float | np.ndarray) -> None:
        if self.target_size == 0:
            self._target = self._scalar(self.target_label, value)
        else:
            self._target = self._vector(self.target_label, value, self.target_size)
