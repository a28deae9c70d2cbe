"""Stepping many independent robots with one hierarchy in one call."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from taskprio.priority import compiled
from taskprio.priority.compiled import layout as lay
from taskprio.revision import REVISION
from taskprio.validation import short_repr

if TYPE_CHECKING:
    from taskprio.priority.solver import TaskPriority

__all__ = ["TaskPriorityBatch"]

#: Below this many robots a batch step runs on one thread (threads cost more than they save).
PARALLEL_MIN = 2000


class TaskPriorityBatch:
    """``n`` robots, each with its own configuration, targets and set-based state, sharing the
    hierarchy, gains, limits and settings of ``controller``.

    Every robot starts with the controller's current targets and activations; set targets
    per robot with :meth:`set_target`. Changes of the controller's tasks (gains, centres,
    limits) and settings reach the batch at its next step; targets and state are the batch's
    own. Robots are stepped on one thread below ``parallel_min`` robots, on numba's threads
    above.

    Example:
        >>> import numpy as np
        >>> from taskprio import TaskPriority
        >>> from taskprio.robots import turtlebot_swiftpro
        >>> from taskprio.tasks import JointLimitTask, PositionTask
        >>> tasks = [*(JointLimitTask(j) for j in ("q1", "q2", "q3", "q4")),
        ...          PositionTask([1.0, 0.2, -0.25], name="ee")]
        >>> batch = TaskPriority(turtlebot_swiftpro(), tasks).batch(3)
        >>> batch.set_target("ee", [[1.0, 0.2, -0.25], [0.5, 0.0, -0.3], [2.0, 1.0, -0.2]])
        >>> Q = np.tile([0, 0, 0, 0.5, -0.5, -0.5, 0], (3, 1))
        >>> batch.step(Q).shape
        (3, 6)
        >>> batch.errors("ee").shape
        (3, 3)
    """

    def __init__(self, controller: TaskPriority, n: int, parallel_min: int = PARALLEL_MIN) -> None:
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise ValueError(f"number of robots must be an integer >= 1, got {short_repr(n)}")
        reason = compiled.unsupported_reason(controller.robot, controller.tasks)
        if reason is not None:
            raise ValueError(f"a batch runs compiled only, and cannot run this hierarchy: "
                             f"{reason}")
        k = compiled.load_kernels()
        self._serial, self._parallel = k.step_batch_serial, k.step_batch_parallel
        self.controller = controller
        self.n = int(n)
        self.parallel_min = int(parallel_min)
        self._step = compiled.CompiledStep(controller, strict=True)
        self._step.repack()
        self._revision = REVISION.value
        row = self._step._work
        self._W = np.tile(row, (self.n, 1))
        self._names = self._step._names
        self._dims = tuple(t.dim for t in self._step._tasks)
        self._nq, self._nv = controller.robot.nq, controller.robot.nv

    # ------------------------------------------------------------- state
    def _index(self, name: str) -> int:
        try:
            return self._names.index(name)
        except ValueError:
            raise KeyError(f"no task {name!r}; tasks: {list(self._names)}") from None

    def set_target(self, name: str, targets: object) -> None:
        """Targets of task ``name`` for every robot: shape ``(n, size)`` (``(n,)`` for a
        scalar target), or one target for all."""
        from taskprio.priority.compiled.backend import _TASK_CODES

        k = self._index(name)
        task = self._step._tasks[k]
        kind = _TASK_CODES[type(task)]
        if kind in (lay.T_POSITION, lay.T_CONFIGURATION):
            size = task.dim
        elif kind in (lay.T_ORIENTATION, lay.T_BASE_ORIENTATION, lay.T_JOINT_POSITION):
            size = 1
        else:
            raise ValueError(f"task {name!r} ({type(task).__name__}) has no target")
        try:
            arr = np.asarray(targets, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"targets of {name!r} must be numbers, got "
                             f"{short_repr(targets)}") from exc
        if size == 1 and arr.ndim == 1 and arr.shape[0] == self.n:
            arr = arr[:, None]
        arr = np.broadcast_to(arr, (self.n, size)) if arr.ndim <= 1 or arr.shape == (
            self.n, size) else arr
        if arr.shape != (self.n, size):
            raise ValueError(f"targets of {name!r} must have shape ({self.n}, {size}), got "
                             f"{np.shape(targets)}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"targets of {name!r} must be finite, got {short_repr(arr)}")
        base = k * lay.W_STRIDE + lay.WT_TARGET
        self._W[:, base:base + size] = arr

    def targets(self, name: str) -> np.ndarray:
        """A copy of the targets of task ``name``, shape ``(n, dim)``."""
        return self._task_values(name, lay.WT_TARGET)

    @property
    def activations(self) -> np.ndarray:
        """Activation of every task for every robot after the last step, ``(n, tasks)``."""
        return self._W[:, lay.WT_ACT:len(self._names) * lay.W_STRIDE:lay.W_STRIDE].copy()

    def errors(self, name: str) -> np.ndarray:
        """Errors of task ``name`` at the last step, ``(n, dim)``."""
        return self._task_values(name, lay.WT_ERR)

    def _task_values(self, name: str, offset: int) -> np.ndarray:
        """A copy of the ``dim`` values of task ``name`` at ``offset`` in its slot of every
        robot's work row, ``(n, dim)``."""
        k = self._index(name)
        base = k * lay.W_STRIDE + offset
        return self._W[:, base:base + self._dims[k]].copy()

    @property
    def scales(self) -> np.ndarray:
        """Velocity-scaling factor ``s`` of every robot at the last step, ``(n,)``."""
        return self._W[:, len(self._names) * lay.W_STRIDE + lay.W_SCALE].copy()

    def reset(self) -> None:
        """Every set-based task of every robot inactive again."""
        for k, t in enumerate(self._step._tasks):
            if t.set_based:
                self._W[:, k * lay.W_STRIDE + lay.WT_ACT] = 0.0

    # ------------------------------------------------------------- stepping
    def step(self, Q: object, out: np.ndarray | None = None) -> np.ndarray:
        """``zeta`` of every robot, shape ``(n, nv)``, for configurations ``Q`` ``(n, nq)``.

        ``ValueError`` names the first robot with a bad configuration (or one whose step
        is not finite); the other robots' steps are done.
        """
        if self._revision != REVISION.value:
            self._refresh()
        if not (type(Q) is np.ndarray and Q.dtype == np.float64 and Q.flags.c_contiguous
                and Q.shape == (self.n, self._nq)):
            try:
                Q = np.ascontiguousarray(Q, dtype=float)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"configurations Q must be numbers, got {short_repr(Q)}") \
                    from exc
            if Q.shape != (self.n, self._nq):
                raise ValueError(f"configurations Q must have shape ({self.n}, {self._nq}), "
                                 f"got {Q.shape}")
        if out is None:
            out = np.empty((self.n, self._nv))
        elif out.shape != (self.n, self._nv) or out.dtype != np.float64 \
                or not out.flags.c_contiguous:
            raise ValueError(f"out must be a C-contiguous float64 array of shape "
                             f"({self.n}, {self._nv})")
        ip, fp = self._step._ipar, self._step._fpar
        if self.n < self.parallel_min:
            kernel = self._serial
            if not kernel.signatures:
                compiled.compile_note("step_batch_serial", "the batch kernel")
            bad = kernel(Q, out, ip, fp, self._W, self._step._sc)
        else:
            kernel = self._parallel
            if not kernel.signatures:
                compiled.compile_note("step_batch_parallel", "the parallel batch kernel")
            # Blocks handed out one at a time (dynamic schedule): a thread that shares its
            # core with another process takes fewer of them instead of holding up the step.
            from numba import set_parallel_chunksize

            before = set_parallel_chunksize(1)
            try:
                bad = kernel(Q, out, ip, fp, self._W, _blocks())
            finally:
                set_parallel_chunksize(before)
        if bad:
            self._raise_bad(Q)
        return out

    def _refresh(self) -> None:
        """Pick up changed gains, limits and settings; keep targets and state."""
        old = self._step._ipar
        self._step._refresh()
        if not np.array_equal(old, self._step._ipar):
            raise ValueError("the controller's hierarchy changed shape; make a new batch")
        self._revision = REVISION.value

    def _raise_bad(self, Q: np.ndarray) -> None:
        status_col = len(self._names) * lay.W_STRIDE + lay.W_STATUS
        bad = np.flatnonzero(self._W[:, status_col] != lay.OK)
        i = int(bad[0])
        status = int(self._W[i, status_col])
        if status == lay.NOT_FINITE_Q:
            self.controller.robot.check_configuration(Q[i])  # raises, naming the entries
        what = "has a non-finite configuration" if status == lay.NOT_FINITE_Q else \
            "has a step out of the kernel's range (extreme configuration, targets or weights)"
        raise ValueError(f"robot {i} of the batch {what}: q = {short_repr(Q[i])}; "
                         f"{len(bad)} robot(s) failed")


def _blocks() -> int:
    """How many blocks a parallel step splits the robots into: eight per numba thread."""
    from numba import get_num_threads

    return 8 * max(1, get_num_threads())
