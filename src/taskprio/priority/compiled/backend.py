"""Packing a hierarchy of built-in tasks into the kernels' arrays, and stepping it.

:class:`CompiledStep` is what :class:`~taskprio.priority.TaskPriority` calls when its backend
is compiled; :class:`~taskprio.priority.compiled.TaskPriorityBatch` steps many robots.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from taskprio.revision import REVISION
from taskprio.robots.swiftpro import SwiftPro
from taskprio.robots.turtlebot_swiftpro import TurtlebotSwiftPro
from taskprio.tasks import (
    BaseOrientationTask,
    ConfigurationTask,
    JointLimitTask,
    JointPositionTask,
    ObstacleTask,
    OrientationTask,
    PositionTask,
)

if TYPE_CHECKING:
    from taskprio.priority.solver import StepRecord, TaskPriority

__all__ = ["CompiledStep", "Unsupported", "unsupported_reason"]

# Layout constants: a copy of those at the top of kernels.py (which imports numba);
# tests check both agree.
from taskprio.priority.compiled import layout as L  # noqa: E402

_TASK_CODES = {
    PositionTask: L.T_POSITION,
    OrientationTask: L.T_ORIENTATION,
    ConfigurationTask: L.T_CONFIGURATION,
    JointPositionTask: L.T_JOINT_POSITION,
    BaseOrientationTask: L.T_BASE_ORIENTATION,
    JointLimitTask: L.T_JOINT_LIMIT,
    ObstacleTask: L.T_OBSTACLE,
}
_POINTS = {"ee": L.POINT_EE, "base": L.POINT_BASE, "arm_base": L.POINT_ARM_BASE}


class Unsupported(Exception):  # noqa: N818 - a reason, not an error shown to users
    """The hierarchy cannot run compiled (the message says why); the Python path runs it."""


class _RobotOnly:
    """What ``JointLimitTask._resolve`` reads from a configuration: the robot."""

    __slots__ = ("robot",)

    def __init__(self, robot: object) -> None:
        self.robot = robot


def unsupported_reason(robot: object, tasks: list) -> str | None:
    """Why ``robot`` and ``tasks`` cannot run compiled, or ``None`` if they can."""
    if type(robot) not in (TurtlebotSwiftPro, SwiftPro):
        return f"robot {type(robot).__name__} is not a built-in model"
    for t in tasks:
        if type(t) not in _TASK_CODES:
            return f"task {t.name!r} ({type(t).__name__}) is not a built-in task"
    return None


def _pack(controller: TaskPriority) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int]]:
    """``(ipar, fpar, work row, indices of the set-based tasks)`` of a controller."""
    robot, tasks = controller.robot, controller.tasks
    reason = unsupported_reason(robot, tasks)
    if reason is not None:
        raise Unsupported(reason)
    nq, nv, nt = robot.nq, robot.nv, len(tasks)
    if nv > 6 or nt == 0:
        raise Unsupported("hierarchy shape")
    ip = np.zeros(L.I_HEADER + nt * L.I_STRIDE, dtype=np.int64)
    fp = np.zeros(L.F_HEADER + nt * L.F_STRIDE)
    wk = np.zeros(nt * L.W_STRIDE + L.W_TAIL)
    whole = type(robot) is TurtlebotSwiftPro
    ip[L.I_ROBOT] = L.ROBOT_WHOLE if whole else L.ROBOT_ARM
    ip[L.I_NQ], ip[L.I_NV], ip[L.I_NTASKS] = nq, nv, nt
    w_isqrt = controller._w_isqrt
    ip[L.I_WEIGHTED] = 0 if w_isqrt is None else 1
    region = controller.damping_region
    ip[L.I_REGION] = 1 if region is None else 0
    fp[L.F_DAMPING] = controller.damping
    fp[L.F_REGION] = 0.0 if region is None else region
    fp[L.F_RANK_TOL] = controller.rank_tolerance
    fp[L.F_INV_MAX:L.F_INV_MAX + nv] = controller._inv_max_velocity
    if w_isqrt is not None:
        fp[L.F_W_ISQRT:L.F_W_ISQRT + nv] = w_isqrt
    arm = robot.params.arm if whole else robot.params
    g = L.F_ROBOT
    fp[g + L.G_LOWER], fp[g + L.G_UPPER] = arm.lower_arm, arm.upper_arm
    fp[g + L.G_SHOULDER], fp[g + L.G_WRIST] = arm.shoulder_offset, arm.wrist_offset
    fp[g + L.G_BASE_H], fp[g + L.G_CUP] = arm.base_height, arm.cup_drop
    if whole:
        p = robot.params
        fp[g + L.G_MOUNT_X], fp[g + L.G_MOUNT_H] = p.arm_mount_x, p.arm_mount_height
        fp[g + L.G_MOUNT_YAW] = p.arm_mount_yaw
        chain = robot.base_chain
        if tuple(chain.revolute) != (True, False):
            raise Unsupported("base chain is not (revolute, prismatic)")
        d = g + L.G_DH
        fp[d:d + 2], fp[d + 2:d + 4], fp[d + 4:d + 6] = chain.d, chain.theta, chain.a
        fp[d + 6:d + 8] = [math.cos(a) for a in chain.alpha]
        fp[d + 8:d + 10] = [math.sin(a) for a in chain.alpha]
    points = 0
    set_based: list[int] = []
    stub = _RobotOnly(robot)
    for k, t in enumerate(tasks):
        io, fo, wt = L.I_HEADER + k * L.I_STRIDE, L.F_HEADER + k * L.F_STRIDE, k * L.W_STRIDE
        kind = _TASK_CODES[type(t)]
        ip[io + L.IT_TYPE], ip[io + L.IT_DIM] = kind, t.dim
        fp[fo + L.FT_GAIN:fo + L.FT_GAIN + t.dim] = t.gain
        if t.feedforward is not None:
            ip[io + L.IT_FF] = 1
            fp[fo + L.FT_FF:fo + L.FT_FF + t.dim] = t.feedforward
        wk[wt + L.WT_ACT] = 1.0
        if kind in (L.T_POSITION, L.T_CONFIGURATION):
            wk[wt:wt + t.dim] = t.target
        elif kind in (L.T_ORIENTATION, L.T_BASE_ORIENTATION, L.T_JOINT_POSITION):
            wk[wt] = t.target
        if kind == L.T_BASE_ORIENTATION and not robot.has_base:
            raise Unsupported("base orientation without a base")  # Python raises the error
        if kind == L.T_JOINT_POSITION:
            j = robot.joint_index(t.joint)
            ip[io + L.IT_I0], ip[io + L.IT_I1] = robot.arm_q_index[j], robot.arm_v_index[j]
        elif kind == L.T_JOINT_LIMIT:
            iq, iv, lower, upper = t._resolve(stub)
            ip[io + L.IT_I0], ip[io + L.IT_I1] = iq, iv
            fp[fo + L.FT_EXTRA:fo + L.FT_EXTRA + 4] = lower, upper, t.alpha, t.delta
        elif kind == L.T_OBSTACLE:
            if t.point not in robot.points or t.point not in _POINTS:
                raise Unsupported(f"point {t.point!r}")  # Python raises the error
            ip[io + L.IT_I0] = _POINTS[t.point]
            ip[io + L.IT_I1] = L.SHAPE_CYLINDER if t.shape == "cylinder" else L.SHAPE_SPHERE
            points |= 1 << _POINTS[t.point]
            fp[fo + L.FT_EXTRA:fo + L.FT_EXTRA + 3] = t.centre
            fp[fo + L.FT_EXTRA + 3] = t.activation_radius
            fp[fo + L.FT_EXTRA + 4] = t.release_radius
        if t.set_based:
            wk[wt + L.WT_ACT] = float(t.activation)
            set_based.append(k)
    ip[L.I_POINTS] = points
    return ip, fp, wk, set_based


class CompiledStep:
    """The compiled step of one controller: packed arrays, scratch and the last record."""

    def __init__(self, controller: TaskPriority, strict: bool = False) -> None:
        from taskprio.priority import compiled

        self._kernel = compiled.load_kernels().step_one
        self._controller = controller
        self._strict = strict
        self._revision = -1
        self._ok = False
        self._sc = np.zeros((L.S_COUNT, 6, 6))

    def supported(self) -> bool:
        """Whether the controller's hierarchy, as it is now, runs compiled."""
        if self._revision != REVISION.value:
            self._refresh()
        return self._ok

    def _refresh(self) -> None:
        try:
            self.repack()
            self._ok = True
        except Unsupported as exc:
            self._ok = False
            self._revision = REVISION.value
            if self._strict:
                raise ValueError(f"backend='compiled' cannot run this hierarchy: {exc}") from None

    def repack(self) -> None:
        """Read every parameter and the set-based state again (``Unsupported`` if the
        hierarchy can no longer run compiled)."""
        c = self._controller
        revision = REVISION.value
        ip, fp, wk, set_based = _pack(c)
        nt = len(c.tasks)
        ip[L.I_WORK] = fp.shape[0]
        self._ipar = ip
        self._fpar = fp
        self._buf = np.concatenate([fp, wk])
        self._work = self._buf[fp.shape[0]:]
        self._tasks = list(c.tasks)
        self._names = tuple(t.name for t in self._tasks)
        self._set_based = [(self._tasks[k], k * L.W_STRIDE + L.WT_ACT) for k in set_based]
        self._nq, self._nv = c.robot.nq, c.robot.nv
        self._scale = nt * L.W_STRIDE + L.W_SCALE
        self._error_slices = [(k * L.W_STRIDE + L.WT_ERR, k * L.W_STRIDE + L.WT_ERR + t.dim)
                              for k, t in enumerate(self._tasks)]
        self._act_index = np.arange(nt) * L.W_STRIDE + L.WT_ACT
        self._revision = revision

    def step(self, q: object) -> np.ndarray | None:
        """``zeta`` for ``q``, or ``None`` when the Python path must run this step (the
        hierarchy changed into one that cannot run compiled, or an extreme input took an
        intermediate result out of the kernel's range: the reference then decides)."""
        if self._revision != REVISION.value:
            self._refresh()
        if not self._ok:
            return None
        zeta = np.empty(self._nv)
        try:
            r = self._kernel(q, zeta, self._ipar, self._buf, self._sc)
        except TypeError:  # not a float64 vector: convert (ValueError for bad input)
            q = np.array(self._controller.robot.check_configuration(q), dtype=float)
            r = self._kernel(q, zeta, self._ipar, self._buf, self._sc)
        if r:
            if r > 0:  # set-based activations changed: the tasks' own state follows
                work = self._work
                for task, i in self._set_based:
                    a = float(work[i])
                    if task.activation != a:
                        task.activation = a
                self._revision = REVISION.value  # (that bumped it; nothing else changed)
                return zeta
            if r == -L.OUT_OF_RANGE:
                self._revision = -1  # the kernel's state is discarded: re-read the tasks'
                return None
            self._controller.robot.check_configuration(q)  # raises the ValueError
            raise ValueError(f"configuration q rejected (status {-r})")  # not reached
        return zeta

    def record(self, zeta: np.ndarray) -> StepRecord:
        """The :class:`StepRecord` of the last compiled step (built when read)."""
        from taskprio.priority.solver import StepRecord

        work = self._work.copy()  # one copy; the errors are views of it
        return StepRecord(self._names, tuple(work[a:b] for a, b in self._error_slices),
                          tuple(work[self._act_index].tolist()), zeta,
                          float(work[self._scale]))
