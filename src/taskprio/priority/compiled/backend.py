"""Packing a hierarchy of built-in tasks into the kernels' arrays, and stepping it.

:class:`CompiledStep` is what :class:`~taskprio.priority.TaskPriority` calls when its backend
is compiled; :class:`~taskprio.priority.compiled.TaskPriorityBatch` steps many robots.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

# Layout constants: a copy of those at the top of kernels.py (which imports numba); a test
# checks both agree.
from taskprio.priority.compiled import layout as lay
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

_empty = np.empty

_TASK_CODES = {
    PositionTask: lay.T_POSITION,
    OrientationTask: lay.T_ORIENTATION,
    ConfigurationTask: lay.T_CONFIGURATION,
    JointPositionTask: lay.T_JOINT_POSITION,
    BaseOrientationTask: lay.T_BASE_ORIENTATION,
    JointLimitTask: lay.T_JOINT_LIMIT,
    ObstacleTask: lay.T_OBSTACLE,
}
_POINTS = {"ee": lay.POINT_EE, "base": lay.POINT_BASE, "arm_base": lay.POINT_ARM_BASE}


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
    ip = np.zeros(lay.I_HEADER + nt * lay.I_STRIDE, dtype=np.int64)
    fp = np.zeros(lay.F_HEADER + nt * lay.F_STRIDE)
    wk = np.zeros(nt * lay.W_STRIDE + lay.W_TAIL)
    whole = type(robot) is TurtlebotSwiftPro
    ip[lay.I_ROBOT] = lay.ROBOT_WHOLE if whole else lay.ROBOT_ARM
    ip[lay.I_NQ], ip[lay.I_NV], ip[lay.I_NTASKS] = nq, nv, nt
    w_isqrt = controller._w_isqrt
    ip[lay.I_WEIGHTED] = 0 if w_isqrt is None else 1
    region = controller.damping_region
    ip[lay.I_REGION] = 1 if region is None else 0
    fp[lay.F_DAMPING] = controller.damping
    fp[lay.F_REGION] = 0.0 if region is None else region
    fp[lay.F_RANK_TOL] = controller.rank_tolerance
    fp[lay.F_INV_MAX:lay.F_INV_MAX + nv] = controller._inv_max_velocity
    if w_isqrt is not None:
        fp[lay.F_W_ISQRT:lay.F_W_ISQRT + nv] = w_isqrt
    arm = robot.params.arm if whole else robot.params
    g = lay.F_ROBOT
    fp[g + lay.G_LOWER], fp[g + lay.G_UPPER] = arm.lower_arm, arm.upper_arm
    fp[g + lay.G_SHOULDER], fp[g + lay.G_WRIST] = arm.shoulder_offset, arm.wrist_offset
    fp[g + lay.G_BASE_H], fp[g + lay.G_CUP] = arm.base_height, arm.cup_drop
    if whole:
        p = robot.params
        fp[g + lay.G_MOUNT_X], fp[g + lay.G_MOUNT_H] = p.arm_mount_x, p.arm_mount_height
        fp[g + lay.G_MOUNT_YAW] = p.arm_mount_yaw
        fp[g + lay.G_COS_MY], fp[g + lay.G_SIN_MY] = math.cos(p.arm_mount_yaw), math.sin(
            p.arm_mount_yaw)
        chain = robot.base_chain
        if tuple(chain.revolute) != (True, False):
            raise Unsupported("base chain is not (revolute, prismatic)")
        d = g + lay.G_DH
        fp[d:d + 2], fp[d + 2:d + 4], fp[d + 4:d + 6] = chain.d, chain.theta, chain.a
        fp[d + 6:d + 8] = [math.cos(a) for a in chain.alpha]
        fp[d + 8:d + 10] = [math.sin(a) for a in chain.alpha]
        fp[g + lay.G_COS_T0], fp[g + lay.G_SIN_T0] = math.cos(chain.theta[0]), math.sin(
            chain.theta[0])
        fp[g + lay.G_COS_T1], fp[g + lay.G_SIN_T1] = math.cos(chain.theta[1]), math.sin(
            chain.theta[1])
    points = 0
    set_based: list[int] = []
    stub = _RobotOnly(robot)
    for k, t in enumerate(tasks):
        io = lay.I_HEADER + k * lay.I_STRIDE
        fo = lay.F_HEADER + k * lay.F_STRIDE
        wt = k * lay.W_STRIDE
        kind = _TASK_CODES[type(t)]
        ip[io + lay.IT_TYPE], ip[io + lay.IT_DIM] = kind, t.dim
        fp[fo + lay.FT_GAIN:fo + lay.FT_GAIN + t.dim] = t.gain
        if t.feedforward is not None:
            ip[io + lay.IT_FF] = 1
            fp[fo + lay.FT_FF:fo + lay.FT_FF + t.dim] = t.feedforward
        wk[wt + lay.WT_ACT] = 1.0
        if kind in (lay.T_POSITION, lay.T_CONFIGURATION):
            wk[wt:wt + t.dim] = t.target
        elif kind in (lay.T_ORIENTATION, lay.T_BASE_ORIENTATION, lay.T_JOINT_POSITION):
            wk[wt] = t.target
        if kind == lay.T_BASE_ORIENTATION and not robot.has_base:
            raise Unsupported("base orientation without a base")  # Python raises the error
        if kind == lay.T_JOINT_POSITION:
            j = robot.joint_index(t.joint)
            ip[io + lay.IT_I0], ip[io + lay.IT_I1] = robot.arm_q_index[j], robot.arm_v_index[j]
        elif kind == lay.T_JOINT_LIMIT:
            iq, iv, lower, upper = t._resolve(stub)
            ip[io + lay.IT_I0], ip[io + lay.IT_I1] = iq, iv
            fp[fo + lay.FT_EXTRA:fo + lay.FT_EXTRA + 4] = lower, upper, t.alpha, t.delta
        elif kind == lay.T_OBSTACLE:
            if t.point not in robot.points or t.point not in _POINTS:
                raise Unsupported(f"point {t.point!r}")  # Python raises the error
            ip[io + lay.IT_I0] = _POINTS[t.point]
            ip[io + lay.IT_I1] = lay.SHAPE_CYLINDER if t.shape == "cylinder" else lay.SHAPE_SPHERE
            points |= 1 << _POINTS[t.point]
            fp[fo + lay.FT_EXTRA:fo + lay.FT_EXTRA + 3] = t.centre
            fp[fo + lay.FT_EXTRA + 3] = t.activation_radius
            fp[fo + lay.FT_EXTRA + 4] = t.release_radius
        if t.set_based:
            wk[wt + lay.WT_ACT] = float(t.activation)
            set_based.append(k)
    ip[lay.I_POINTS] = points
    return ip, fp, wk, set_based


class CompiledStep:
    """The compiled step of one controller: packed arrays, scratch and the last record."""

    def __init__(self, controller: TaskPriority, strict: bool = False) -> None:
        from taskprio.priority import compiled

        self._kernel = compiled.load_step()
        self._controller = controller
        self._strict = strict
        self._revision = -1
        #: The revision for which the packed arrays are current and runnable (-1: none):
        #: ``TaskPriority.step`` runs the kernel directly while it is REVISION.value.
        self._live = -1
        self._ok = False
        self._sc = np.zeros((lay.S_COUNT, 6, 6))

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
            self._live = -1
            if self._strict:
                raise ValueError(f"backend='compiled' cannot run this hierarchy: {exc}") from None

    def repack(self) -> None:
        """Read every parameter and the set-based state again (``Unsupported`` if the
        hierarchy can no longer run compiled)."""
        c = self._controller
        revision = REVISION.value
        ip, fp, wk, set_based = _pack(c)
        nt = len(c.tasks)
        ip[lay.I_WORK] = fp.shape[0]
        self._ipar = ip
        self._fpar = fp
        # The single step's one buffer (kernels.step_one): fpar, work row, ipar's bits,
        # scratch, and where ipar and the scratch start.
        io = fp.shape[0] + wk.shape[0]
        so = io + ip.shape[0]
        header = np.array([io, ip.shape[0], so], dtype=float)
        self._buf = np.concatenate([fp, wk, ip.view(np.float64), self._sc.ravel(), header])
        self._work = self._buf[fp.shape[0]:io]
        self._tasks = list(c.tasks)
        self._names = tuple(t.name for t in self._tasks)
        self._set_based = [(self._tasks[k], k * lay.W_STRIDE + lay.WT_ACT) for k in set_based]
        self._nq, self._nv = c.robot.nq, c.robot.nv
        self._scale = nt * lay.W_STRIDE + lay.W_SCALE
        self._error_slices = [(k * lay.W_STRIDE + lay.WT_ERR, k * lay.W_STRIDE + lay.WT_ERR + t.dim)
                              for k, t in enumerate(self._tasks)]
        self._act_index = np.arange(nt) * lay.W_STRIDE + lay.WT_ACT
        self._revision = self._live = revision

    def step(self, q: object) -> np.ndarray | None:
        """``zeta`` for ``q``, or ``None`` when the Python path must run this step (the
        hierarchy changed into one that cannot run compiled, or an extreme input took an
        intermediate result out of the kernel's range: the reference then decides).
        (``TaskPriority.step`` inlines the common case: same revision, float64 ``q``, no
        activation change.)"""
        if self._revision != REVISION.value:
            self._refresh()
        if not self._ok:
            return None
        zeta = _empty(self._nv)
        try:
            r = self._kernel(q, zeta, self._buf)
        except TypeError:  # not a float64 vector
            r = None
        return zeta if r == 0 else self.finish(r, q, zeta)

    def finish(self, r: int | None, q: object, zeta: np.ndarray) -> np.ndarray | None:
        """The rest of a step whose kernel returned ``r`` (not 0): ``None`` for a ``q``
        that is not a float64 vector (converted, then stepped), activation changes passed
        on to the tasks, or ``None`` when the reference must run the step."""
        if r is None:  # convert (ValueError for bad input)
            q = np.array(self._controller.robot.check_configuration(q), dtype=float)
            r = self._kernel(q, zeta, self._buf)
            if r == 0:
                return zeta
        if r > 0:  # set-based activations changed: the tasks' own state follows
            work = self._work
            for task, i in self._set_based:
                a = float(work[i])
                if task.activation != a:
                    task.activation = a
            # (that bumped the revision; nothing else changed)
            self._revision = self._live = REVISION.value
            return zeta
        if r == -lay.OUT_OF_RANGE:
            self._revision = self._live = -1  # the kernel's state is discarded: re-read
            return None
        self._controller.robot.check_configuration(q)  # raises the ValueError
        raise ValueError(f"configuration q rejected (status {-r})")  # not reached

    def record(self, zeta: np.ndarray) -> StepRecord:
        """The :class:`StepRecord` of the last compiled step (built when read)."""
        from taskprio.priority.solver import StepRecord

        work = self._work.copy()  # one copy; the errors are views of it
        return StepRecord(self._names, tuple(work[a:b] for a, b in self._error_slices),
                          tuple(work[self._act_index].tolist()), zeta,
                          float(work[self._scale]))
