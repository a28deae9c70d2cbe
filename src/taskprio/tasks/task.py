"""Base class of every task of the task-priority controller."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from taskprio.configuration import Configuration
from taskprio.revision import bump
from taskprio.validation import check_scalar, check_vector, short_repr

__all__ = ["TargetTask", "Task", "frozen"]


def frozen(arr: np.ndarray) -> np.ndarray:
    """``arr`` made read-only: task parameters change by assignment only, which is what a
    compiled controller notices (:mod:`taskprio.revision`)."""
    arr.flags.writeable = False
    return arr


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
        what = f"{self.name}: gain"
        if np.ndim(value) == 0:  # type: ignore[arg-type]
            arr = np.full(self.dim, check_scalar(what, value))
        else:
            arr = check_vector(what, value, self.dim).copy()
        if np.any(arr < 0):
            raise ValueError(f"{what} must be >= 0, got {short_repr(value)}")
        self._gain = frozen(arr)

    @property
    def feedforward(self) -> np.ndarray | None:
        """Feed-forward task velocity, or ``None``."""
        return self._feedforward

    @feedforward.setter
    def feedforward(self, value: np.ndarray | None) -> None:
        self._feedforward = (
            None if value is None
            else frozen(check_vector(f"{self.name}: feedforward", value, self.dim).copy())
        )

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
        what = f"{self.name}: {self.target_label}"
        if self.target_size == 0:
            self._target = check_scalar(what, value)
        else:
            self._target = frozen(check_vector(what, value, self.target_size).copy())
