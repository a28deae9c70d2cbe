"""The recursive task-priority redundancy resolution of the report (Algorithm 2).

With the corrections of ``shared/REFERENCE.md``: the projector is updated with an exact
pseudo-inverse, ``P_i = P_{i-1} - pinv(Jbar_i) Jbar_i`` (the report prints +), while the
velocity update uses damped least squares; solution weighting replaces ``J^T`` by
``W^-1 J^T`` in both inverses; velocity scaling (Algorithm 3) uses absolute values and keeps
the direction of ``zeta``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from taskprio.configuration import Configuration
from taskprio.robots.model import RobotModel, check_vector
from taskprio.tasks.task import Task

__all__ = ["StepRecord", "TaskPriority", "scale_velocity"]


@dataclass(frozen=True)
class StepRecord:
    """What one controller step did, for logging and for behaviours that wait on errors.

    Attributes:
        names: task names, in priority order.
        errors: each task's error (its ``compute_error``), same order.
        activations: each task's activation ``a`` (0 = inactive).
        zeta: the velocity returned (after scaling).
        scale: the velocity-scaling factor ``s`` applied (1.0 when none was needed).
    """

    names: tuple[str, ...]
    errors: tuple[np.ndarray, ...]
    activations: tuple[float, ...]
    zeta: np.ndarray
    scale: float

    def error_of(self, name: str) -> np.ndarray:
        """The error of the task called ``name``."""
        try:
            return self.errors[self.names.index(name)]
        except ValueError:
            raise KeyError(f"no task {name!r} in this step; tasks: {list(self.names)}") from None


def scale_velocity(zeta: np.ndarray, max_velocity: np.ndarray) -> tuple[np.ndarray, float]:
    """Algorithm 3 with absolute values: ``s = max_i |zeta_i| / max_i``; when ``s > 1`` the
    whole of ``zeta`` is divided by ``s`` (every DOF within its limit, direction kept).

    Returns:
        ``(scaled zeta, s)``.
    """
    s = float(np.max(np.abs(zeta) / max_velocity))
    if s > 1.0:
        return zeta / s, s
    return zeta, 1.0


class TaskPriority:
    """Recursive task-priority controller with DLS, solution weighting and velocity scaling.

    Args:
        robot: a :class:`~taskprio.robots.model.RobotModel` (arm alone or whole robot).
        tasks: tasks in decreasing priority (first = highest).
        damping: ``lambda`` of the damped least-squares inverse (>= 0).
        damping_region: singular value below which damping is applied; the damping rises
            smoothly from 0 at ``damping_region`` to ``damping`` at a singular value of 0
            (the "tuned" DLS of the report, exact away from singularities). ``None`` applies
            the constant ``damping`` everywhere, as the report's plain DLS.
        max_velocity: per-DOF limits of ``|zeta_i|`` for velocity scaling (scalar or nv
            values, > 0); default the robot's ``max_velocity``.
        weights: diagonal of the weighting matrix ``W`` (nv values, > 0; a larger weight uses
            that DOF less), or ``None`` for no weighting. Changeable at run time.
        rank_tolerance: singular values below this count as zero in the projector's exact
            pseudo-inverse.

    Example:
        >>> import numpy as np
        >>> from taskprio.robots import turtlebot_swiftpro
        >>> from taskprio.tasks import PositionTask, JointLimitTask
        >>> robot = turtlebot_swiftpro()
        >>> tasks = [JointLimitTask(j) for j in ("q1", "q2", "q3", "q4")]
        >>> tasks.append(PositionTask([1.0, 0.2, -0.25]))
        >>> controller = TaskPriority(robot, tasks, damping=0.05)
        >>> zeta = controller.step(np.array([0, 0, 0, 0.5, -0.5, -0.5, 0]))
        >>> zeta.shape
        (6,)
    """

    def __init__(
        self,
        robot: RobotModel,
        tasks: Iterable[Task],
        damping: float = 0.05,
        damping_region: float | None = 0.1,
        max_velocity: float | np.ndarray | None = None,
        weights: np.ndarray | None = None,
        rank_tolerance: float = 1e-6,
    ) -> None:
        self.robot = robot
        self.tasks = tasks  # type: ignore[assignment]
        self.damping = damping
        self.damping_region = damping_region
        self.max_velocity = robot.max_velocity if max_velocity is None else max_velocity
        self.weights = weights
        if not (math.isfinite(rank_tolerance) and rank_tolerance > 0):
            raise ValueError(f"rank_tolerance must be > 0, got {rank_tolerance}")
        self.rank_tolerance = float(rank_tolerance)
        self.last: StepRecord | None = None
        self._eye = np.eye(robot.nv)

    # ------------------------------------------------------------- parameters
    @property
    def tasks(self) -> list[Task]:
        """The task hierarchy, highest priority first."""
        return self._tasks

    @tasks.setter
    def tasks(self, tasks: Iterable[Task]) -> None:
        tasks = list(tasks)
        for t in tasks:
            if not isinstance(t, Task):
                raise ValueError(f"tasks must be Task instances, got {t!r}")
        names = [t.name for t in tasks]
        if len(set(names)) != len(names):
            raise ValueError(f"task names must be unique, got {names}")
        self._tasks = tasks

    @property
    def damping(self) -> float:
        """DLS damping ``lambda``."""
        return self._damping

    @damping.setter
    def damping(self, value: float) -> None:
        value = float(value)
        if not math.isfinite(value) or value < 0:
            raise ValueError(f"damping must be finite and >= 0, got {value}")
        self._damping = value

    @property
    def damping_region(self) -> float | None:
        """Singular value below which damping acts (``None``: everywhere)."""
        return self._damping_region

    @damping_region.setter
    def damping_region(self, value: float | None) -> None:
        if value is not None:
            value = float(value)
            if not math.isfinite(value) or value <= 0:
                raise ValueError(f"damping_region must be > 0 or None, got {value}")
        self._damping_region = value

    @property
    def max_velocity(self) -> np.ndarray:
        """Per-DOF velocity limits, shape (nv,)."""
        return self._max_velocity

    @max_velocity.setter
    def max_velocity(self, value: float | np.ndarray) -> None:
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 0:
            arr = np.full(self.robot.nv, float(arr))
        arr = check_vector("max_velocity", arr, self.robot.nv, self.robot.velocity_names)
        if np.any(arr <= 0):
            raise ValueError(f"max_velocity must be > 0 for every DOF, got {arr.tolist()}")
        self._max_velocity = arr

    @property
    def weights(self) -> np.ndarray | None:
        """Diagonal of ``W`` or ``None`` (no weighting)."""
        return self._weights

    @weights.setter
    def weights(self, value: np.ndarray | None) -> None:
        if value is None:
            self._weights = None
            self._w_isqrt = None
            return
        arr = check_vector("weights", value, self.robot.nv, self.robot.velocity_names)
        if np.any(arr <= 0):
            raise ValueError(f"weights must be > 0 for every DOF, got {arr.tolist()}")
        self._weights = arr
        self._w_isqrt = 1.0 / np.sqrt(arr)

    def reset(self) -> None:
        """Reset the activation state of every set-based task."""
        for t in self._tasks:
            t.reset()

    # ------------------------------------------------------------- the algorithm
    def step(self, q: np.ndarray) -> np.ndarray:
        """One controller step: the quasi-velocities ``zeta`` (shape (nv,)) for ``q``.

        Always finite and within ``max_velocity``. Records errors and activations in
        :attr:`last`. ``ValueError`` for a bad ``q``.
        """
        conf = Configuration(self.robot, q)
        zeta = np.zeros(self.robot.nv)
        P: np.ndarray | None = None  # None stands for the identity (no active task yet)
        pending: tuple[np.ndarray, np.ndarray] | None = None
        w_isqrt = self._w_isqrt
        errors: list[np.ndarray] = []
        activations: list[float] = []
        for task in self._tasks:
            a = task.compute_activation(conf)
            err = task.compute_error(conf)
            errors.append(err)
            activations.append(a)
            if a == 0.0:
                continue
            if pending is not None:  # projector update of the previous active task, lazily
                P = (self._eye if P is None else P) - pending[0] @ pending[1]
                pending = None
            J = task.compute_jacobian(conf)
            xdot = task.desired_velocity(err)
            if a != 1.0:
                xdot = a * xdot
            Jbar = J if P is None else J @ P
            Jt = Jbar if w_isqrt is None else Jbar * w_isqrt
            dls, pinv = self._inverses(Jt)
            if w_isqrt is not None:
                dls = w_isqrt[:, None] * dls
                if pinv is not None:
                    pinv = w_isqrt[:, None] * pinv
            zeta = zeta + dls @ (xdot - J @ zeta)
            if pinv is not None:
                pending = (pinv, Jbar)
        zeta, s = scale_velocity(zeta, self._max_velocity)
        if not math.isfinite(zeta.sum()):  # cannot happen with validated inputs; never send NaN
            raise FloatingPointError(f"task-priority solution is not finite: {zeta.tolist()}")
        self.last = StepRecord(
            tuple(t.name for t in self._tasks), tuple(errors), tuple(activations), zeta, s
        )
        return zeta

    def _inverses(self, Jt: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """DLS inverse and exact pseudo-inverse (``None`` when ``Jt`` has rank 0) of a
        (weighted, projected) task Jacobian ``Jt`` (m x n)."""
        lam2 = self._damping * self._damping
        region = self._damping_region
        tol = self.rank_tolerance
        m = Jt.shape[0]
        if m == 1:
            row = Jt[0]
            s2 = float(row @ row)
            k = _dls_factor(math.sqrt(s2), lam2, region)
            col = row.reshape(-1, 1)
            dls = col * (k / s2) if s2 > 0.0 else col * 0.0
            return dls, (col / s2 if s2 > tol * tol else None)
        A = Jt @ Jt.T
        if m == 3 and (region is not None or lam2 == 0.0):
            # Well-conditioned 3-row task (the EE position): one closed-form inverse serves
            # both, since the damping is zero outside the damping region.
            inv = _inverse3_if_conditioned(A, max(region or 0.0, tol))
            if inv is not None:
                pinv = Jt.T @ inv
                return pinv, pinv
        evals, U = np.linalg.eigh(A)
        evals = np.maximum(evals, 0.0)
        sv = np.sqrt(evals)
        if region is None:
            lam2_i = np.full(m, lam2)
        else:
            lam2_i = np.where(sv < region, lam2 * (1.0 - (sv / region) ** 2), 0.0)
        den = evals + lam2_i
        d_dls = np.divide(1.0, den, out=np.zeros(m), where=den > 0.0)
        keep = sv > tol
        d_pinv = np.divide(1.0, evals, out=np.zeros(m), where=keep)
        JtU = Jt.T @ U
        dls = (JtU * d_dls) @ U.T
        pinv = (JtU * d_pinv) @ U.T if np.any(keep) else None
        return dls, pinv


def _dls_factor(s: float, lam2: float, region: float | None) -> float:
    """``s^2 / (s^2 + lambda(s)^2)``: the DLS gain of one singular direction (times 1/s
    gives the inverse). With a damping region ``eps``: ``lambda(s)^2 = lambda^2 (1 -
    (s/eps)^2)`` below ``eps``, 0 above."""
    if region is not None:
        if s >= region:
            return 1.0
        lam2 = lam2 * (1.0 - (s / region) ** 2)
    den = s * s + lam2
    return s * s / den if den > 0 else 0.0


def _inverse3_if_conditioned(A: np.ndarray, s_min: float) -> np.ndarray | None:
    """Inverse of a symmetric positive semi-definite 3 x 3 ``A = J J^T`` when every singular
    value of ``J`` is certainly at least ``s_min``; ``None`` otherwise.

    The bound: ``lambda_min = det / (lambda_1 lambda_2) >= det / c_2`` where
    ``c_2 = lambda_1 lambda_2 + lambda_1 lambda_3 + lambda_2 lambda_3`` is the sum of the
    principal 2 x 2 minors (the diagonal of the cofactor matrix).
    """
    (a, b, c), (_, e, f), (_, _, i) = A.tolist()
    c00, c01, c02 = e * i - f * f, c * f - b * i, b * f - c * e
    c11, c12, c22 = a * i - c * c, b * c - a * f, a * e - b * b
    det = a * c00 + b * c01 + c * c02
    c2 = c00 + c11 + c22
    if c2 <= 0.0 or det < s_min * s_min * c2:
        return None
    return np.array([[c00, c01, c02], [c01, c11, c12], [c02, c12, c22]]) / det


def task_names(tasks: Sequence[Task]) -> list[str]:
    """Names of ``tasks`` (helper for logs)."""
    return [t.name for t in tasks]
