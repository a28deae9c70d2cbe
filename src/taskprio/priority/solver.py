"""The recursive task-priority redundancy resolution of the report (Algorithm 2).

With the corrections of ``shared/REFERENCE.md``: the projector is updated with an exact
pseudo-inverse, ``P_i = P_{i-1} - pinv(Jbar_i) Jbar_i`` (the report prints +), while the
velocity update uses damped least squares; solution weighting replaces ``J^T`` by
``W^-1 J^T`` in both inverses; velocity scaling (Algorithm 3) uses absolute values and keeps
the direction of ``zeta``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from taskprio.configuration import Configuration
from taskprio.revision import bump
from taskprio.robots.model import RobotModel, check_vector
from taskprio.tasks.task import Task

if TYPE_CHECKING:
    from taskprio.priority.compiled import TaskPriorityBatch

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
    return _scale(zeta, (1.0 / np.asarray(max_velocity, dtype=float)).tolist())


def _scale(zeta: np.ndarray, inv_max: list[float]) -> tuple[np.ndarray, float]:
    """:func:`scale_velocity` with the limits given as their inverses (Python floats):
    the form the controller step precomputes."""
    s = 0.0
    for z_i, inv_i in zip(zeta.tolist(), inv_max, strict=True):
        r = abs(z_i) * inv_i
        if r > s:
            s = r
    if s > 1.0:
        return zeta / s, s
    return zeta, 1.0


class TaskPriority:
    """Recursive task-priority controller with DLS, solution weighting and velocity scaling.

    Args:
        robot: a :class:`~taskprio.robots.model.RobotModel` (arm alone or whole robot).
        tasks: tasks in decreasing priority (first = highest).
        damping: ``lambda`` of the damped least-squares inverse (>= 0).
        damping_region: smallest singular value of a task's (projected, weighted) Jacobian
            below which damping is applied; the damping rises smoothly from 0 at
            ``damping_region`` to ``damping`` when that singular value reaches 0 (the
            report's "tuned" DLS: exact inversion away from singularities). ``None`` applies
            the constant ``damping`` everywhere, as the report's plain DLS.
        max_velocity: per-DOF limits of ``|zeta_i|`` for velocity scaling (scalar or nv
            values, > 0); default the robot's ``max_velocity``.
        weights: diagonal of the weighting matrix ``W`` (nv values, > 0; a larger weight uses
            that DOF less), or ``None`` for no weighting. Changeable at run time.
        rank_tolerance: singular values below this count as zero in the projector's exact
            pseudo-inverse.
        backend: ``"auto"`` (default) runs the compiled kernels of
            :mod:`taskprio.priority.compiled` when every task is a built-in one and the robot
            a built-in model, this Python code otherwise; ``"compiled"`` insists (a
            ``ValueError`` says why it cannot); ``"python"`` always runs this code. Both give
            the same results; the tasks' own state (set-based activations) stays in sync.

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
        backend: str = "auto",
    ) -> None:
        self.robot = robot
        self.tasks = tasks  # type: ignore[assignment]
        self.damping = damping
        self.damping_region = damping_region
        self.max_velocity = robot.max_velocity if max_velocity is None else max_velocity
        self.weights = weights
        self.rank_tolerance = rank_tolerance
        self._last_src: object = None
        self._eye = np.eye(robot.nv)
        self._compiled = None
        self.backend = backend

    # ------------------------------------------------------------- backend
    @property
    def backend(self) -> str:
        """The backend asked for: ``"auto"``, ``"compiled"`` or ``"python"``."""
        return self._backend

    @backend.setter
    def backend(self, value: str) -> None:
        if value not in ("auto", "compiled", "python"):
            raise ValueError(f"backend must be 'auto', 'compiled' or 'python', got {value!r}")
        from taskprio.priority import compiled

        self._compiled = None
        if value == "compiled" and not compiled.available():
            raise ValueError("backend='compiled' needs numba (pip install numba)")
        if value == "compiled":
            reason = compiled.unsupported_reason(self.robot, self._tasks)
            if reason is not None:
                raise ValueError(f"backend='compiled' cannot run this hierarchy: {reason}")
        if value != "python" and compiled.available():
            self._compiled = compiled.CompiledStep(self, strict=value == "compiled")
        self._backend = value

    @property
    def active_backend(self) -> str:
        """The backend that runs the next step: ``"compiled"`` or ``"python"``."""
        c = self._compiled
        return "compiled" if c is not None and c.supported() else "python"

    def batch(self, n: int) -> TaskPriorityBatch:
        """``n`` independent copies of this controller, stepped together: see
        :class:`~taskprio.priority.compiled.TaskPriorityBatch`."""
        from taskprio.priority.compiled import TaskPriorityBatch

        return TaskPriorityBatch(self, n)

    @property
    def last(self) -> StepRecord | None:
        """What the last step did (:class:`StepRecord`), built when read; ``None`` before
        the first step."""
        src = self._last_src
        if src is None or type(src) is StepRecord:
            return src
        if len(src) == 5:  # the Python step
            tasks, errors, activations, zeta, s = src
            rec = StepRecord(tuple(t.name for t in tasks), tuple(errors), tuple(activations),
                             zeta, s)
        else:  # the compiled step: (zeta, its CompiledStep)
            rec = src[1].record(src[0])
        self._last_src = rec
        return rec

    # ------------------------------------------------------------- parameters
    # Every setter bumps the revision: a compiled step then repacks its parameters.
    @property
    def robot(self) -> RobotModel:
        """The kinematic model."""
        return self._robot

    @robot.setter
    def robot(self, robot: RobotModel) -> None:
        if not isinstance(robot, RobotModel):
            raise ValueError(f"robot must be a RobotModel, got {robot!r}")
        self._robot = robot
        bump()

    @property
    def rank_tolerance(self) -> float:
        """Singular values below this count as zero in the projector's pseudo-inverse."""
        return self._rank_tolerance

    @rank_tolerance.setter
    def rank_tolerance(self, value: float) -> None:
        value = float(value)
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"rank_tolerance must be > 0, got {value}")
        self._rank_tolerance = value
        bump()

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
        bump()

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
        bump()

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
        bump()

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
        self._inv_max_velocity = (1.0 / arr).tolist()
        bump()

    @property
    def weights(self) -> np.ndarray | None:
        """Diagonal of ``W`` or ``None`` (no weighting)."""
        return self._weights

    @weights.setter
    def weights(self, value: np.ndarray | None) -> None:
        if value is None:
            self._weights = None
            self._w_isqrt = None
            bump()
            return
        arr = check_vector("weights", value, self.robot.nv, self.robot.velocity_names)
        if np.any(arr <= 0):
            raise ValueError(f"weights must be > 0 for every DOF, got {arr.tolist()}")
        self._weights = arr
        self._w_isqrt = 1.0 / np.sqrt(arr)
        bump()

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
        compiled = self._compiled
        if compiled is not None:
            zeta = compiled.step(q)
            if zeta is not None:
                self._last_src = (zeta, compiled)
                return zeta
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
            zeta = dls @ xdot if P is None else zeta + dls @ (xdot - J @ zeta)
            if pinv is not None:
                pending = (pinv, Jbar)
        zeta, s = _scale(zeta, self._inv_max_velocity)  # Algorithm 3
        if not math.isfinite(zeta.sum()):  # cannot happen with validated inputs; never send NaN
            raise FloatingPointError(f"task-priority solution is not finite: {zeta.tolist()}")
        self._last_src = (self._tasks, errors, activations, zeta, s)
        return zeta

    def _lambda2(self, s_min: float) -> float:
        """Squared damping for a task whose smallest singular value is ``s_min``."""
        lam2 = self._damping * self._damping
        region = self._damping_region
        if region is None:
            return lam2
        if s_min >= region:
            return 0.0
        return lam2 * (1.0 - (s_min / region) ** 2)

    def _inverses(self, Jt: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """DLS inverse ``Jt^T (Jt Jt^T + lambda^2 I)^-1`` and exact pseudo-inverse (``None``
        when ``Jt`` has rank 0) of a (weighted, projected) task Jacobian ``Jt`` (m x n).

        The damping follows the task's smallest singular value (:meth:`_lambda2`).
        """
        tol = self.rank_tolerance
        m = Jt.shape[0]
        if m == 1:
            s2 = 0.0
            for v in Jt[0].tolist():
                s2 += v * v
            col = Jt.T
            den = s2 + self._lambda2(math.sqrt(s2))
            dls = col * (1.0 / den) if den > 0.0 else col * 0.0
            return dls, (col * (1.0 / s2) if s2 > tol * tol else None)
        A = Jt @ Jt.T
        if m == 3:
            # Closed form for the common 3-row task (EE position): no LAPACK call.
            a = A.tolist()
            ev_min = _min_eigenvalue3(a)
            if ev_min > 1e-9 * (a[0][0] + a[1][1] + a[2][2]) and ev_min > tol * tol:
                pinv = Jt.T @ np.array(_inverse3(a, 0.0))
                lam2 = self._lambda2(math.sqrt(ev_min))
                dls = pinv if lam2 == 0.0 else Jt.T @ np.array(_inverse3(a, lam2))
                return dls, pinv
        evals, U = np.linalg.eigh(A)
        evals = np.maximum(evals, 0.0)
        lam2 = self._lambda2(math.sqrt(float(evals[0])))
        den = evals + lam2
        d_dls = np.divide(1.0, den, out=np.zeros(m), where=den > 0.0)
        keep = evals > tol * tol
        d_pinv = np.divide(1.0, evals, out=np.zeros(m), where=keep)
        JtU = Jt.T @ U
        dls = (JtU * d_dls) @ U.T
        pinv = (JtU * d_pinv) @ U.T if np.any(keep) else None
        return dls, pinv


def _min_eigenvalue3(a: list[list[float]]) -> float:
    """Smallest eigenvalue of a symmetric 3 x 3 matrix (closed form, O. K. Smith 1961)."""
    a00, a01, a02 = a[0]
    a11, a12, a22 = a[1][1], a[1][2], a[2][2]
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1
    if p2 <= 0.0:
        return q
    p = math.sqrt(p2 / 6.0)
    det_b = (b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02)
             + a02 * (a01 * a12 - b11 * a02))
    r = max(-1.0, min(1.0, det_b / (2.0 * p * p * p)))
    phi = math.acos(r) / 3.0
    return q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)


def _inverse3(a: list[list[float]], shift: float) -> list[list[float]]:
    """Inverse of the symmetric 3 x 3 matrix ``a + shift I`` by cofactors."""
    a00, a01, a02 = a[0][0] + shift, a[0][1], a[0][2]
    a11, a12, a22 = a[1][1] + shift, a[1][2], a[2][2] + shift
    c00, c01, c02 = a11 * a22 - a12 * a12, a02 * a12 - a01 * a22, a01 * a12 - a02 * a11
    c11, c12, c22 = a00 * a22 - a02 * a02, a01 * a02 - a00 * a12, a00 * a11 - a01 * a01
    inv_det = 1.0 / (a00 * c00 + a01 * c01 + a02 * c02)
    return [
        [c00 * inv_det, c01 * inv_det, c02 * inv_det],
        [c01 * inv_det, c11 * inv_det, c12 * inv_det],
        [c02 * inv_det, c12 * inv_det, c22 * inv_det],
    ]
