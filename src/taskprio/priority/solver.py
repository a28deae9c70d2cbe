"""The recursive task-priority redundancy resolution of the report (Algorithm 2).

With the corrections of ``docs/reference.md``: the projector is updated with an exact
pseudo-inverse, ``P_i = P_{i-1} - pinv(Jbar_i) Jbar_i`` (the report prints +), while the
velocity update uses damped least squares; solution weighting replaces ``J^T`` by
``W^-1 J^T`` in both inverses; velocity scaling (Algorithm 3) uses absolute values and keeps
the direction of ``zeta``.

Numerical guards (the step returns a finite ``zeta`` within ``max_velocity`` or raises
``ValueError`` naming the input; never another exception):

* Parameters are checked when assigned: ``damping`` finite >= 0, ``damping_region`` finite
  > 0 or None, ``rank_tolerance`` finite >= ``MIN_RANK_TOLERANCE`` (1e-150), ``weights``
  in ``WEIGHT_RANGE`` ([1e-300, 1e300]), ``max_velocity`` finite >= ``MIN_MAX_VELOCITY``
  (1e-300).
* Rank: a singular direction of ``Jt`` (singular value ``s``) is inverted by the
  pseudo-inverse when ``s > tol`` and by DLS when ``s**2 + lambda**2 > tol**2``; otherwise it
  contributes nothing, so both inverses are bounded by ``1 / tol``. Directions with
  ``s <= RESIDUE * |J W^-1/2|_F`` (1e-9 of the task's own Jacobian) are rounding residue of
  a null space used up by earlier tasks and contribute nothing either. The 3 x 3 closed
  forms are used only when the smallest eigenvalue of ``Jt Jt^T`` exceeds ``1e-9 * trace``,
  ``tol**2`` and the residue floor and the cofactor determinant exceeds
  ``1e-30 * trace**3``; otherwise the SVD of ``Jt``.
* Projector: ``pinv(Jbar) Jbar`` of a task with more than one row is formed from an
  orthonormal basis of its kept row space (:meth:`TaskPriority._row_basis`), accurate to
  ``eps / s_min`` where the product of the two would lose ``eps / s_min**2``.
* Scale: a task Jacobian with ``trace(Jt Jt^T)`` outside ``[2**-300, 2**300]`` (or not
  finite) is divided by the power of two ``c`` of its largest entry first
  (``dls(Jt) = dls(Jt / c) / c`` with ``lambda / c``, ``region / c``, ``tol / c``); a
  non-finite one raises ``ValueError`` (task named). ``lambda**2 = inf`` gives a zero DLS
  inverse.
* Task velocities: a non-finite ``gain * error + feedforward`` raises ``ValueError`` (task,
  gain and error named); when one exceeds ``HUGE_VELOCITY`` (1e100) in the sum of its
  absolute values, or composing ``zeta`` overflows, ``zeta`` is composed again from the
  velocities divided by ``2**e`` (exact, linearity) and scaled without forming
  ``zeta * 2**e``; if even that overflows, ``ValueError`` names the parameters.
* Scaling: ``zeta / (s * (1 + 2**-50))`` so that rounding never leaves a limit; when
  ``|zeta_i| / max_i`` overflows, ``zeta`` is normalised first and the entries clamped.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from taskprio.configuration import Configuration
from taskprio.revision import REVISION, bump
from taskprio.robots.model import RobotModel
from taskprio.tasks.task import Task
from taskprio.validation import check_scalar, check_vector, short_repr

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


#: Smallest accepted ``max_velocity`` entry: its inverse and the ratios of the scaling stay
#: normal floats.
MIN_MAX_VELOCITY = 1e-300
#: Task velocities (task units / s) above which the solution is composed from normalised
#: velocities, so that no intermediate product can overflow.
HUGE_VELOCITY = 1e100
#: Accepted range of each weight (their ratio stays within what float64 can resolve
#: through the weighted projectors).
WEIGHT_RANGE = (1e-300, 1e300)
#: Directions of a projected task Jacobian with a singular value up to this fraction of the
#: task's own Jacobian (Frobenius norm) are rounding residue and are not inverted
#: (:func:`_residue_floor2`).
RESIDUE = 1e-9
#: Smallest accepted ``rank_tolerance``: its square is still a normal float.
MIN_RANK_TOLERANCE = 1e-150
#: Range of the trace of ``Jt Jt^T`` in which the unscaled inverses cannot overflow or
#: underflow (squares and cubes of its entries stay normal floats); outside it the task
#: Jacobian is rescaled by a power of two first (:meth:`TaskPriority._inverses_scaled`).
_SAFE_LO, _SAFE_HI = 2.0**-300, 2.0**300
_FLOAT_MAX = sys.float_info.max
_empty = np.empty
#: 1 + 8 units in the last place: the margin of the velocity scaling's division.
_SCALE_MARGIN = 1.0 + 2.0**-50


def scale_velocity(zeta: np.ndarray, max_velocity: np.ndarray) -> tuple[np.ndarray, float]:
    """Algorithm 3 with absolute values: ``s = max_i |zeta_i| / max_i``; when ``s > 1`` the
    whole of ``zeta`` is divided by ``s`` (every DOF within its limit, direction kept).

    Returns:
        ``(scaled zeta, s)``; every ``|zeta_i| <= max_i`` exactly (the division carries a
        margin of 8 ulp against rounding); ``s`` is capped at the largest float.

    Raises:
        ValueError: a non-finite ``zeta`` or a limit that is not a finite number
            ``>= MIN_MAX_VELOCITY``, or sizes that differ.
    """
    size = np.size(max_velocity) if np.ndim(max_velocity) else np.size(zeta)  # type: ignore
    limits = _check_max_velocity(max_velocity, size)
    zeta = check_vector("velocity zeta", zeta, size)
    return _scale(zeta, (1.0 / limits).tolist(), limits.tolist())


def _check_max_velocity(value: object, size: int, names: tuple[str, ...] = ()) -> np.ndarray:
    """``max_velocity`` as a new array of ``size`` finite limits >= MIN_MAX_VELOCITY."""
    if np.ndim(value) == 0:  # type: ignore[arg-type]
        arr = np.full(size, check_scalar("max_velocity", value))
    else:
        arr = check_vector("max_velocity", value, size, names).copy()
    if not np.all(arr >= MIN_MAX_VELOCITY):
        raise ValueError(f"max_velocity must be >= {MIN_MAX_VELOCITY} for every DOF, got "
                         f"{short_repr(arr)}")
    return arr


def _scale(
    zeta: np.ndarray, inv_max: list[float], max_v: list[float]
) -> tuple[np.ndarray, float]:
    """:func:`scale_velocity` for a finite ``zeta`` with the limits and their inverses
    given as Python floats: the form the controller step precomputes."""
    zl = zeta.tolist()
    s = 0.0
    for z_i, inv_i in zip(zl, inv_max, strict=True):
        r = abs(z_i) * inv_i
        if r > s:
            s = r
    if s <= 1.0:
        return zeta, 1.0
    if s != math.inf:
        # Dividing by s * (1 + 8u) instead of s keeps every |zeta_i| <= max_i despite the
        # four roundings of 1/max_i, |zeta_i| * inv_i, the margin and the division.
        return zeta / (s * _SCALE_MARGIN), s
    # |zeta_i| / max_i beyond the float range: normalise zeta first (exactly)
    zl = _normalised(zl)[0]
    div = max(abs(z_i) * inv_i for z_i, inv_i in zip(zl, inv_max, strict=True))
    return np.array(_clamped(zl, div, max_v)), _FLOAT_MAX


def _normalised(values: list[float]) -> tuple[list[float], int]:
    """``values * 2**-e`` with the largest magnitude in [0.5, 1), and ``e`` (exact)."""
    e = math.frexp(max(map(abs, values)))[1]
    return [math.ldexp(v, -e) for v in values], e


def _clamped(zl: list[float], div: float, max_v: list[float]) -> list[float]:
    """``zl / div`` with every entry clamped to ``[-max_i, max_i]`` (the division may round
    one ulp past a limit)."""
    return [min(max(z_i / div, -m), m) for z_i, m in zip(zl, max_v, strict=True)]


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
            values, finite, >= ``MIN_MAX_VELOCITY`` = 1e-300); default the robot's
            ``max_velocity``.
        weights: diagonal of the weighting matrix ``W`` (nv values in ``WEIGHT_RANGE`` =
            [1e-300, 1e300]; a larger weight uses that DOF less), or ``None`` for no
            weighting. Changeable at run time.
        rank_tolerance: singular values below this count as zero in the projector's exact
            pseudo-inverse, and directions whose damped singular value
            ``sqrt(s**2 + lambda**2)`` is below it are not inverted by DLS either (finite,
            >= ``MIN_RANK_TOLERANCE`` = 1e-150).
        backend: ``"auto"`` (default) runs the compiled kernels of
            :mod:`taskprio.priority.compiled` when every task is a built-in one and the robot
            a built-in model, this Python code otherwise; ``"compiled"`` insists (a
            ``ValueError`` says why it cannot); ``"python"`` always runs this code. Both give
            the same results (extreme inputs are handed to this code by the compiled step);
            the tasks' own state (set-based activations) stays in sync.

    Every parameter is checked when assigned (``ValueError`` naming it); see the module
    docstring for the numerical guards of :meth:`step`.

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
            raise ValueError(f"robot must be a RobotModel, got {short_repr(robot)}")
        self._robot = robot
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
                raise ValueError(f"tasks must be Task instances, got {short_repr(t)}")
        names = [t.name for t in tasks]
        if len(set(names)) != len(names):
            raise ValueError(f"task names must be unique, got {short_repr(names)}")
        self._tasks = tasks
        bump()

    @property
    def damping(self) -> float:
        """DLS damping ``lambda``."""
        return self._damping

    @damping.setter
    def damping(self, value: float) -> None:
        value = check_scalar("damping", value)
        if value < 0:
            raise ValueError(f"damping must be >= 0, got {value!r}")
        self._damping = value
        bump()

    @property
    def rank_tolerance(self) -> float:
        """Singular values below this count as zero (see the class docstring)."""
        return self._rank_tolerance

    @rank_tolerance.setter
    def rank_tolerance(self, value: float) -> None:
        tol = check_scalar("rank_tolerance", value)
        if not tol >= MIN_RANK_TOLERANCE:
            raise ValueError(f"rank_tolerance must be >= {MIN_RANK_TOLERANCE}, got {tol!r}")
        self._rank_tolerance = tol
        bump()

    @property
    def damping_region(self) -> float | None:
        """Singular value below which damping acts (``None``: everywhere)."""
        return self._damping_region

    @damping_region.setter
    def damping_region(self, value: float | None) -> None:
        if value is not None:
            value = check_scalar("damping_region", value)
            if value <= 0:
                raise ValueError(f"damping_region must be > 0 or None, got {value!r}")
        self._damping_region = value
        bump()

    @property
    def max_velocity(self) -> np.ndarray:
        """Per-DOF velocity limits, shape (nv,)."""
        return self._max_velocity

    @max_velocity.setter
    def max_velocity(self, value: float | np.ndarray) -> None:
        arr = _check_max_velocity(value, self.robot.nv, self.robot.velocity_names)
        self._max_velocity = arr
        self._max_velocity_list = arr.tolist()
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
            self._extreme_weights = False
            bump()
            return
        arr = check_vector("weights", value, self.robot.nv, self.robot.velocity_names).copy()
        lo, hi = WEIGHT_RANGE
        if not np.all((arr >= lo) & (arr <= hi)):
            raise ValueError(f"weights must lie in [{lo}, {hi}] for every DOF (> 0), got "
                             f"{short_repr(arr)}")
        self._weights = arr
        self._w_isqrt = 1.0 / np.sqrt(arr)
        self._extreme_weights = bool(np.any((arr < 1e-50) | (arr > 1e50)))
        bump()

    def reset(self) -> None:
        """Reset the activation state of every set-based task."""
        for t in self._tasks:
            t.reset()

    # ------------------------------------------------------------- the algorithm
    def step(self, q: np.ndarray) -> np.ndarray:
        """One controller step: the quasi-velocities ``zeta`` (shape (nv,)) for ``q``.

        Always finite and within ``max_velocity``. Records errors and activations in
        :attr:`last`.

        Raises:
            ValueError: a bad ``q``, or inputs whose solution cannot be computed in float64:
                a task velocity ``gain * error + feedforward`` that is not finite (named
                task, gain and error), a weighted Jacobian or a solution that overflows
                (named parameters).
        """
        compiled = self._compiled
        if compiled is not None:
            # CompiledStep.step, inlined for its common case (parameters unchanged since
            # the last step, a float64 q, no activation change): each Python call and
            # attribute costs a visible share of a step of about a microsecond.
            if compiled._live == REVISION.value:
                zeta = _empty(compiled._nv)
                try:
                    r = compiled._kernel(q, zeta, compiled._buf)
                except TypeError:  # not a float64 vector: converted by finish
                    r = None
                if r != 0:
                    zeta = compiled.finish(r, q, zeta)
            else:
                zeta = compiled.step(q)
            if zeta is not None:
                self._last_src = (zeta, compiled)
                return zeta
        conf = Configuration(self.robot, q)
        if self._extreme_weights:  # overflow is expected on the way and handled: no warnings
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                return self._step(conf)
        return self._step(conf)

    def _step(self, conf: Configuration) -> np.ndarray:
        """:meth:`step` for a checked configuration."""
        zeta = np.zeros(self.robot.nv)
        P: np.ndarray | None = None  # None stands for the identity (no active task yet)
        pending: tuple[np.ndarray, np.ndarray] | None = None
        w_isqrt = self._w_isqrt
        errors: list[np.ndarray] = []
        activations: list[float] = []
        solved: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        huge = False  # a task velocity beyond HUGE_VELOCITY: compose normalised instead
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
            if not sum(map(abs, xdot.tolist())) <= HUGE_VELOCITY:  # also for inf, nan
                if not np.all(np.isfinite(xdot)):
                    raise _velocity_error(task, err, xdot)
                huge = True
            Jbar = J if P is None else J @ P
            Jt = Jbar if w_isqrt is None else Jbar * w_isqrt
            floor2 = _residue_floor2(J if w_isqrt is None else J * w_isqrt)
            inverses = self._inverses(Jt, floor2)
            if inverses is None:
                raise ValueError(
                    f"task {task.name!r}: its projected, weighted Jacobian is not finite "
                    f"(weights {short_repr(self._weights)}): values too large to compute with"
                )
            dls, pinv = inverses
            if w_isqrt is not None:
                dls = w_isqrt[:, None] * dls
                if pinv is not None:
                    pinv = w_isqrt[:, None] * pinv
            if not huge:
                zeta = dls @ xdot if not solved else zeta + dls @ (xdot - J @ zeta)
            solved.append((J, xdot, dls))
            if pinv is not None and Jt.shape[0] == 1:
                pending = (pinv, Jbar)
            elif pinv is not None:  # pinv(Jbar) Jbar = W^-1/2 Q Q^T W^1/2 (see _row_basis)
                Q = self._row_basis(Jt, floor2)
                pending = (Q, Q.T) if w_isqrt is None else (w_isqrt[:, None] * Q,
                                                              Q.T / w_isqrt)
        if not huge and math.isfinite(sum(zeta.tolist())):
            zeta, s = _scale(zeta, self._inv_max_velocity, self._max_velocity_list)  # Alg. 3
        else:  # huge task velocities or an overflow on the way: compose normalised
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                zeta, s = self._recompose(solved)
        self._last_src = (self._tasks, errors, activations, zeta, s)
        return zeta

    def _recompose(
        self, solved: list[tuple[np.ndarray, np.ndarray, np.ndarray]]
    ) -> tuple[np.ndarray, float]:
        """Algorithm 2's composition and Algorithm 3 for huge (finite) task velocities or
        when composing overflowed: ``zeta`` is linear in the task velocities, so it is
        composed from them divided by ``2**e`` (exact; the largest becomes < 1) and the
        velocity scaling is applied to ``zeta' * 2**e`` without forming it."""
        big = max(max(map(abs, xdot.tolist())) for _, xdot, _ in solved)
        e = math.frexp(big)[1]
        zeta = np.zeros(self.robot.nv)
        for i, (J, xdot, dls) in enumerate(solved):
            x = np.ldexp(xdot, -e)
            zeta = dls @ x if i == 0 else zeta + dls @ (x - J @ zeta)
        zl = zeta.tolist()
        if not all(map(math.isfinite, zl)):
            raise ValueError(
                "the task-priority solution overflows float64 even with normalised task "
                f"velocities (weights {short_repr(self._weights)}, damping {self._damping!r}, "
                f"rank_tolerance {self.rank_tolerance!r}): values too large to compute with"
            )
        if not any(zl):
            return np.zeros(self.robot.nv), 1.0
        zl, k = _normalised(zl)  # zeta = zl * 2**(e + k), max |zl| in [0.5, 1)
        e += k
        inv_max = self._inv_max_velocity
        s_hat = max(abs(z_i) * inv_i for z_i, inv_i in zip(zl, inv_max, strict=True))
        log2_s = math.log2(s_hat) + e  # s = s_hat * 2**e, without overflow
        if log2_s <= 0.0:  # within the limits: zeta itself (clamped against rounding)
            limits = self._max_velocity
            return np.clip(np.ldexp(np.array(zl), e), -limits, limits), 1.0
        s = _FLOAT_MAX if log2_s >= 1023.0 else math.ldexp(s_hat, e)
        return np.array(_clamped(zl, s_hat, self._max_velocity_list)), s

    def _row_basis(self, Jt: np.ndarray, floor2: float) -> np.ndarray:
        """Orthonormal basis (columns) of the row space of ``Jt`` that its pseudo-inverse
        keeps (the directions with singular value above ``rank_tolerance``).

        The projector update ``pinv(Jbar) @ Jbar`` equals ``W^-1/2 Q Q^T W^1/2`` for this
        ``Q`` of ``Jt = Jbar W^-1/2``. Formed as that product, its error grows as
        ``eps / sigma_min**2`` (the eigenvalues of ``Jt Jt^T`` carry an absolute error of
        ``eps * sigma_max**2``); from ``Q`` it is ``eps / sigma_min``, as accurate as the
        subspace itself is. ``Q`` holds the right singular vectors of ``Jt`` kept by the
        rank test and the residue floor (as :meth:`_inverses_svd`; a Jacobian too large or
        small to square is first divided by a power of two: the same row space).
        """
        tol = self._rank_tolerance
        if not _SAFE_LO <= float(np.sum(Jt * Jt)) <= _SAFE_HI:
            e = math.frexp(float(np.max(np.abs(Jt))))[1]
            Jt = np.ldexp(Jt, -e)
            tol, floor2 = _pow2_scaled(tol, -e), _pow2_scaled(floor2, -2 * e)
        _, s, Vt = np.linalg.svd(Jt, full_matrices=False)
        return Vt[(s > tol) & (s * s > floor2)].T

    def _lambda2(self, s_min: float) -> float:
        """Squared damping for a task whose smallest singular value is ``s_min``."""
        return _damping2(s_min, self._damping, self._damping_region)

    def _inverses(
        self, Jt: np.ndarray, floor2: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray | None] | None:
        """DLS inverse ``Jt^T (Jt Jt^T + lambda^2 I)^-1`` and exact pseudo-inverse (``None``
        when ``Jt`` has rank 0) of a (weighted, projected) task Jacobian ``Jt`` (m x n);
        ``None`` when ``Jt`` is not finite.

        The damping follows the task's smallest singular value (:meth:`_lambda2`).
        Directions of ``Jt Jt^T`` with eigenvalue ``ev`` are inverted by the pseudo-inverse
        when ``ev > tol**2`` and by DLS when ``ev + lambda**2 > tol**2`` (``tol`` =
        ``rank_tolerance``); others contribute nothing. Both inverses are therefore bounded
        by ``1 / tol``. Directions with ``ev <= floor2`` (rounding residue of a used-up null
        space, :func:`_residue_floor2`) contribute to neither. A Jacobian whose
        ``trace(Jt Jt^T)`` lies outside ``[2**-300, 2**300]`` is solved rescaled
        (:meth:`_inverses_scaled`).
        """
        tol = self._rank_tolerance
        tol2 = tol * tol
        m = Jt.shape[0]
        if m == 1:
            s2 = 0.0
            for v in Jt[0].tolist():
                s2 += v * v
            if s2 <= floor2:  # residue: nothing to invert
                return Jt.T * 0.0, None
            if not _SAFE_LO <= s2 <= _SAFE_HI:  # also for nan
                return self._inverses_scaled(Jt, floor2)
            col = Jt.T
            den = s2 + self._lambda2(math.sqrt(s2))
            dls = col * (1.0 / den) if den > tol2 else col * 0.0
            return dls, (col * (1.0 / s2) if s2 > tol2 else None)
        A = Jt @ Jt.T
        a = A.tolist()
        trace = a[0][0] + a[1][1] + (a[2][2] if m == 3 else sum(a[i][i] for i in range(2, m)))
        if not _SAFE_LO <= trace <= _SAFE_HI:  # also for inf, nan
            return self._inverses_scaled(Jt, floor2)
        if m == 3:
            # Closed form for the common 3-row task (EE position): no LAPACK call.
            ev_min = _min_eigenvalue3(a)
            if ev_min > 1e-9 * trace and ev_min > tol2 and ev_min > floor2:
                inv = _inverse3(a, 0.0)
                lam2 = self._lambda2(math.sqrt(ev_min))
                inv_dls = inv if lam2 == 0.0 else _inverse3(a, lam2)
                if inv is not None and inv_dls is not None:
                    pinv = Jt.T @ np.array(inv)
                    dls = pinv if inv_dls is inv else Jt.T @ np.array(inv_dls)
                    return dls, pinv
        return self._inverses_svd(Jt, self._damping, self._damping_region, tol, floor2)

    def _inverses_scaled(
        self, Jt: np.ndarray, floor2: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray | None] | None:
        """:meth:`_inverses` of a Jacobian too large or too small to square: it is divided
        by ``c = 2**e`` (exact) so that its largest entry is in ``[0.5, 1)``; then
        ``dls(Jt) = dls_c(Jt / c) / c`` with the damping ``lambda / c`` and the rank
        tolerance ``tol / c``."""
        c = float(np.max(np.abs(Jt)))
        if not math.isfinite(c):
            return None
        if c == 0.0:
            return np.zeros(Jt.T.shape), None
        e = math.frexp(c)[1]
        region = self._damping_region
        with np.errstate(over="ignore", under="ignore"):  # scaled tolerances may leave range
            Jn = np.ldexp(Jt, -e)
            dls, pinv = self._inverses_svd(
                Jn, _pow2_scaled(self._damping, -e),
                None if region is None else _pow2_scaled(region, -e),
                _pow2_scaled(self._rank_tolerance, -e), _pow2_scaled(floor2, -2 * e),
            )
            return np.ldexp(dls, -e), (None if pinv is None else np.ldexp(pinv, -e))

    @staticmethod
    def _inverses_svd(
        Jt: np.ndarray, damping: float, region: float | None, tol: float, floor2: float = 0.0,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Both inverses of ``Jt`` from its singular value decomposition, with the damping,
        damping region, rank tolerance and residue floor given in the units of this ``Jt``.
        (The SVD, not the eigenvalues of ``Jt Jt^T``: those carry an absolute error of
        ``eps * sigma_max**2``, so a small singular value taken from them is only good to
        ``eps * sigma_max**2 / sigma``.)

        Thresholds compare square roots (``sqrt(s**2 + lambda**2) > tol``, ``s > tol``)
        so that no square of a tolerance can overflow or underflow."""
        U, s, Vt = np.linalg.svd(Jt, full_matrices=False)
        lam2 = _damping2(float(s[-1]), damping, region)
        s2 = s * s
        den = s2 + lam2
        real = s2 > floor2  # (not residue)
        d_dls = np.divide(1.0, den, out=np.zeros(s.shape), where=(np.sqrt(den) > tol) & real)
        keep = (s > tol) & real
        d_pinv = np.divide(1.0, s2, out=np.zeros(s.shape), where=keep)
        V = Vt.T * s  # sum_i v_i s_i d_i u_i^T
        dls = (V * d_dls) @ U.T
        pinv = (V * d_pinv) @ U.T if np.any(keep) else None
        return dls, pinv


def _velocity_error(task: Task, err: np.ndarray, xdot: np.ndarray) -> ValueError:
    return ValueError(
        f"task {task.name!r}: desired velocity {short_repr(xdot)} = gain "
        f"{short_repr(task.gain)} * error {short_repr(err)} + feedforward "
        f"{short_repr(task.feedforward)} is not finite: values too large to compute with"
    )


def _residue_floor2(Jw: np.ndarray) -> float:
    """``(RESIDUE * |Jw|_F)**2`` for a task's own (weighted, unprojected) Jacobian ``Jw``:
    eigenvalues of a projected ``Jt Jt^T`` up to this are rounding residue of a null space
    that earlier tasks used up (0 in exact arithmetic; their size and direction are noise
    that DLS would amplify by ``1 / lambda**2``), and neither inverse uses them. 0 when the
    square leaves the float range (no floor)."""
    f2 = RESIDUE * RESIDUE * float(np.vdot(Jw, Jw))
    return f2 if f2 < _FLOAT_MAX else 0.0


def _damping2(s_min: float, damping: float, region: float | None) -> float:
    """The squared damping ``lambda**2`` of a task whose smallest singular value is
    ``s_min``: ``damping**2`` for ``region=None``, else
    ``damping**2 * (1 - (s_min / region)**2)`` below ``region`` and 0 above it. Never
    raises: an overflowing ``damping**2`` is ``inf`` (full damping: a zero inverse)."""
    lam2 = damping * damping
    if region is None or lam2 == 0.0 or s_min == 0.0:
        return lam2
    if s_min >= region:
        return 0.0
    t = s_min / region
    return lam2 * (1.0 - t * t)


def _pow2_scaled(x: float, e: int) -> float:
    """``x * 2**e`` exactly, ``inf`` or 0.0 beyond the float range (never raises)."""
    return float(np.ldexp(x, e))


def _min_eigenvalue3(a: list[list[float]]) -> float:
    """Smallest eigenvalue of a symmetric 3 x 3 matrix (closed form, O. K. Smith 1961).

    For entries whose squares and cubes are normal floats (``|a_ij| <= 2**300``); the
    deviator is divided by its scale ``p`` before its determinant is taken, so a nearly
    isotropic matrix (tiny ``p``) cannot divide by an underflowed ``p**3``.
    """
    a00, a01, a02 = a[0]
    a11, a12, a22 = a[1][1], a[1][2], a[2][2]
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1
    if p2 <= 0.0:
        return q
    p = math.sqrt(p2 / 6.0)
    inv_p = 1.0 / p
    b00, b11, b22 = b00 * inv_p, b11 * inv_p, b22 * inv_p
    c01, c02, c12 = a01 * inv_p, a02 * inv_p, a12 * inv_p
    det_b = (b00 * (b11 * b22 - c12 * c12) - c01 * (c01 * b22 - c12 * c02)
             + c02 * (c01 * c12 - b11 * c02))
    r = max(-1.0, min(1.0, 0.5 * det_b))
    phi = math.acos(r) / 3.0
    return q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)


def _inverse3(a: list[list[float]], shift: float) -> list[list[float]] | None:
    """Inverse of the symmetric 3 x 3 matrix ``a + shift I`` by cofactors, or ``None`` when
    it is not positive definite to working precision (then the caller falls back to an
    eigen-decomposition).

    A matrix whose trace is outside ``[2**-300, 2**300]`` (a huge ``shift``) is divided by
    a power of two near its trace first, so no cofactor overflows; an infinite ``shift``
    gives the zero matrix (the limit).
    """
    if shift == math.inf:
        return [[0.0] * 3 for _ in range(3)]
    a00, a01, a02 = a[0][0] + shift, a[0][1], a[0][2]
    a11, a12, a22 = a[1][1] + shift, a[1][2], a[2][2] + shift
    trace = a00 + a11 + a22
    k = 1.0
    if not _SAFE_LO <= trace <= _SAFE_HI:
        if not math.isfinite(trace) or trace <= 0.0:
            return None
        e = math.frexp(trace)[1]
        k = math.ldexp(1.0, -e)  # exact
        a00, a01, a02, a11, a12, a22 = (v * k for v in (a00, a01, a02, a11, a12, a22))
    c00, c01, c02 = a11 * a22 - a12 * a12, a02 * a12 - a01 * a22, a01 * a12 - a02 * a11
    c11, c12, c22 = a00 * a22 - a02 * a02, a01 * a02 - a00 * a12, a00 * a11 - a01 * a01
    det = a00 * c00 + a01 * c01 + a02 * c02
    t = trace * k  # the trace of the (rescaled) matrix
    if not det > 1e-30 * t * t * t:
        return None
    inv_det = k / det
    return [
        [c00 * inv_det, c01 * inv_det, c02 * inv_det],
        [c01 * inv_det, c11 * inv_det, c12 * inv_det],
        [c02 * inv_det, c12 * inv_det, c22 * inv_det],
    ]
