"""numba kernels of the compiled controller backend: kinematics, tasks, the recursive solve.

The same computation as :class:`~taskprio.priority.TaskPriority` with the built-in robots and
tasks, written on scalars and preallocated scratch so that one step allocates nothing. The
kernels mirror the Python reference operation by operation (same formulas, same branches,
same order), so both agree to rounding; tests compare them on thousands of configurations.

Everything compiled lives in this one file on purpose: numba's on-disk cache (``cache=True``)
is keyed on the source file of each compiled function, so a kernel that called code of
another file could be loaded stale after that file changed.

Data layout (the constants below): a hierarchy is packed into ``ipar`` (int64, structure),
``fpar`` (float64, parameters shared by every robot of a batch) and one float64 *work row*
per robot (targets, set-based activation state and the step's record).
"""

from __future__ import annotations

import math

import numpy as np
from numba import float64, int64, njit, prange
from numba.types import Array

# ---------------------------------------------------------------- robots
ROBOT_WHOLE = 0  #: TurtlebotSwiftPro: q = [x, y, theta, q1..q4], zeta = [v, w, dq1..dq4]
ROBOT_ARM = 1  #: SwiftPro alone: q = zeta = [q1..q4]

# ---------------------------------------------------------------- tasks
T_POSITION = 0
T_ORIENTATION = 1
T_CONFIGURATION = 2
T_JOINT_POSITION = 3
T_BASE_ORIENTATION = 4
T_JOINT_LIMIT = 5
T_OBSTACLE = 6

POINT_EE, POINT_BASE, POINT_ARM_BASE = 0, 1, 2
SHAPE_SPHERE, SHAPE_CYLINDER = 0, 1

# ---------------------------------------------------------------- ipar
I_ROBOT, I_NQ, I_NV, I_NTASKS, I_WEIGHTED, I_REGION, I_POINTS = 0, 1, 2, 3, 4, 5, 6
I_HEADER = 8
#: Per task: type, dim, i0 (q index / point), i1 (zeta column / shape), has feedforward.
IT_TYPE, IT_DIM, IT_I0, IT_I1, IT_FF = 0, 1, 2, 3, 4
I_STRIDE = 5

# ---------------------------------------------------------------- fpar
F_DAMPING, F_REGION, F_RANK_TOL = 0, 1, 2
F_INV_MAX = 3  #: nv values
F_W_ISQRT = 9  #: nv values
F_ROBOT = 15  #: robot geometry, F_ROBOT_SIZE values
# Robot geometry (offsets from F_ROBOT).
G_LOWER, G_UPPER, G_SHOULDER, G_WRIST, G_BASE_H, G_CUP = 0, 1, 2, 3, 4, 5
G_MOUNT_X, G_MOUNT_H, G_MOUNT_YAW = 6, 7, 8
G_DH = 9  #: base chain: d0, d1, theta0, theta1, a0, a1, cos(alpha0), cos(alpha1),
#: sin(alpha0), sin(alpha1)
#: cos and sin of the constant angles: mount yaw, DH theta0 and theta1
G_COS_MY, G_SIN_MY, G_COS_T0, G_SIN_T0, G_COS_T1, G_SIN_T1 = 19, 20, 21, 22, 23, 24
F_ROBOT_SIZE = 25
F_HEADER = F_ROBOT + F_ROBOT_SIZE
#: Per task: gain[4], feedforward[4], then the set-based parameters (joint limit:
#: lower, upper, alpha, delta; obstacle: cx, cy, cz, r_activation, r_release).
FT_GAIN, FT_FF, FT_EXTRA = 0, 4, 8
F_STRIDE = 13

# ---------------------------------------------------------------- work row (per robot)
#: Per task: target[4], activation, error[4].
WT_TARGET, WT_ACT, WT_ERR = 0, 4, 5
W_STRIDE = 9
#: After the tasks: scale s, number of activation changes in the step.
W_SCALE, W_CHANGES, W_STATUS = 0, 1, 2  #: (status: per robot, of a batch step)
W_TAIL = 3

# ---------------------------------------------------------------- status codes
OK = 0
BAD_SIZE = 1  #: q has the wrong length
NOT_FINITE_Q = 2  #: q has a NaN or an infinity
OUT_OF_RANGE = 3  #: an intermediate result is not finite or beyond RANGE: the Python
#: reference decides what such extreme inputs give
RANGE = 1e100
RANGE_J = 1e50  #: (task Jacobians: their squares must stay far from overflow)
#: The reference's constants (priority/solver.py): the trace range of unscaled inverses,
#: the task velocity beyond which it composes normalised, the scaling's margin.
SAFE_LO, SAFE_HI = 2.0**-300, 2.0**300
HUGE_VELOCITY = 1e100
SCALE_MARGIN = 1.0 + 2.0**-50
RESIDUE = 1e-9
FLOAT_MAX = 1.7976931348623157e308

#: Scratch matrices (each 6 x 6) used by one step.
S_JEE, S_JBASE, S_JARMB, S_P, S_J, S_JBAR, S_JT, S_DLS, S_PINV = 0, 1, 2, 3, 4, 5, 6, 7, 8
S_PEND_PINV, S_PEND_JBAR, S_A, S_U, S_VEC, S_TMP = 9, 10, 11, 12, 13, 14
S_COUNT = 15
#: Rows of S_VEC: EE position, base point, arm-base point, xdot, eigenvalues, temporary.
V_EE, V_BASE, V_ARMB, V_XDOT, V_EVAL, V_TMP = 0, 1, 2, 3, 4, 5
I_WORK = 7  #: offset of the work row in the single-step buffer

_JIT = {"cache": True, "nogil": True, "error_model": "numpy", "_nrt": False}
# Compile time: numba's own inlining (``inline="always"``) types and lowers the inlined code
# again in every caller; with every helper inlined into the step and the step inlined into
# the single-step kernel and twice into the batch loop, a cold compile took about 100 s of
# CPU. The step is therefore compiled once (one explicit signature, :data:`_STEP_SIG`) and
# called by the thin kernels around it, which numba inlines instead; the small helpers, and
# the kinematics, are inlined into the step (called, they cost the single step about 0.1 us
# and the batch a third of its speed). :func:`_row_basis` (multi-row tasks above the last),
# :func:`_flush` (the projector's factors full) and :func:`_svd_rows` (rank-deficient tasks)
# stay calls. Cold compile of every kernel: about 21 s of CPU (was 102-113 s); the batch
# steps about 5 % slower than with the step inlined into its loop (which costs 21 s more).
_JIT_HELPER = _JIT  #: helpers compiled once and called
_JIT_INLINE = {**_JIT, "inline": "always"}  #: helpers inlined into their caller
_JIT_ALLOC = {"cache": True, "nogil": True, "error_model": "numpy"}
_TWO_PI = 2.0 * math.pi
_VEC = float64[::1]
_ANY_VEC = Array(float64, 1, "A")
#: q (any layout), zeta, ipar, fpar, work row(s), work offset, scratch
_STEP_SIG = int64(_ANY_VEC, _VEC, int64[::1], _VEC, _VEC, int64, float64[:, :, ::1])


# ============================================================== kinematics
@njit(**_JIT_INLINE)
def wrap_angle(angle: float) -> float:
    """:func:`taskprio.kinematics.unicycle.wrap_angle`."""
    a = np.fmod(angle + math.pi, _TWO_PI)
    if a <= 0.0:
        a += _TWO_PI
    return a - math.pi


@njit(**_JIT_INLINE)
def _dh_angle(i, c_th, s_th, fp):
    """(cos, sin) of the DH angle of base link ``i``: ``theta0 + th`` (revolute, from
    cos/sin of ``th`` by the sum formulas), ``theta1`` (prismatic joint: constant)."""
    g = F_ROBOT
    if i == 0:
        c0, s0 = fp[g + G_COS_T0], fp[g + G_SIN_T0]
        return c0 * c_th - s0 * s_th, s0 * c_th + c0 * s_th
    return fp[g + G_COS_T1], fp[g + G_SIN_T1]


@njit(**_JIT_INLINE)
def _base_frames(x, y, c_th, s_th, fp, fr):
    """DH frames of the base chain (``DHChain.joint_frames`` with a floor translation):
    fr[0] = z0, fr[1] = O0, fr[2] = z1, fr[3] = O1 (rows of a 6 x 6 scratch)."""
    g = F_ROBOT + G_DH
    r00, r01, r02 = 1.0, 0.0, 0.0
    r10, r11, r12 = 0.0, 1.0, 0.0
    r20, r21, r22 = 0.0, 0.0, 1.0
    ox, oy, oz = x, y, 0.0
    for i in range(2):
        fr[2 * i, 0], fr[2 * i, 1], fr[2 * i, 2] = r02, r12, r22
        fr[2 * i + 1, 0], fr[2 * i + 1, 1], fr[2 * i + 1, 2] = ox, oy, oz
        d = fp[g + 0] if i == 0 else fp[g + 1] + 0.0  # (prismatic: joint value 0)
        ct, st = _dh_angle(i, c_th, s_th, fp)
        ca, sa = fp[g + 6 + i], fp[g + 8 + i]
        a = fp[g + 4 + i]
        tx, ty = a * ct, a * st
        ox, oy, oz = (
            ox + r00 * tx + r01 * ty + r02 * d,
            oy + r10 * tx + r11 * ty + r12 * d,
            oz + r20 * tx + r21 * ty + r22 * d,
        )
        b0, b1 = -st * ca, ct * ca
        c0, c1 = st * sa, -ct * sa
        r00, r01, r02 = (r00 * ct + r01 * st, r00 * b0 + r01 * b1 + r02 * sa,
                         r00 * c0 + r01 * c1 + r02 * ca)
        r10, r11, r12 = (r10 * ct + r11 * st, r10 * b0 + r11 * b1 + r12 * sa,
                         r10 * c0 + r11 * c1 + r12 * ca)
        r20, r21, r22 = (r20 * ct + r21 * st, r20 * b0 + r21 * b1 + r22 * sa,
                         r20 * c0 + r21 * c1 + r22 * ca)


@njit(**_JIT_INLINE)
def _base_columns(fr, px, py, pz, J, rows):
    """Columns ``v`` (0) and ``w`` (1) of Algorithm 1 at point p into the first ``rows``
    rows of J."""
    zx, zy, zz = fr[0, 0], fr[0, 1], fr[0, 2]
    rx, ry, rz = px - fr[1, 0], py - fr[1, 1], pz - fr[1, 2]
    w = (zy * rz - zz * ry, zz * rx - zx * rz, zx * ry - zy * rx, zx, zy, zz)
    vx, vy, vz = fr[2, 0], fr[2, 1], fr[2, 2]
    v = (vx, vy, vz, 0.0, 0.0, 0.0)
    for k in range(rows):
        J[k, 0] = v[k]
        J[k, 1] = w[k]


@njit(**_JIT_INLINE)
def _whole_kinematics(q, fp, sc, points):
    """Cup position, yaw, Jacobian (and the base / arm-base points when ``points`` asks) of
    the Turtlebot + Swift Pro, as ``TurtlebotSwiftPro``. Returns the cup yaw."""
    g = F_ROBOT
    lower, upper = fp[g + G_LOWER], fp[g + G_UPPER]
    shoulder, wrist = fp[g + G_SHOULDER], fp[g + G_WRIST]
    base_h, cup = fp[g + G_BASE_H], fp[g + G_CUP]
    mx, mh, myaw = fp[g + G_MOUNT_X], fp[g + G_MOUNT_H], fp[g + G_MOUNT_YAW]
    x, y, th, q1, q2, q3, q4 = q[0], q[1], q[2], q[3], q[4], q[5], q[6]
    vec = sc[S_VEC]
    # Four sines and cosines; those of sums of angles by the sum formulas (they differ
    # from the reference's direct ones by rounding only).
    c_th, s_th = math.cos(th), math.sin(th)
    c1, s1 = math.cos(q1), math.sin(q1)
    c2, s2 = math.cos(q2), math.sin(q2)
    c3, s3 = math.cos(q3), math.sin(q3)
    c_my, s_my = fp[g + G_COS_MY], fp[g + G_SIN_MY]
    c, s = c_th * c_my - s_th * s_my, s_th * c_my + c_th * s_my  # of yaw = th + mount yaw
    u_x, u_y = c * c1 - s * s1, s * c1 + c * s1  # of phi = yaw + q1
    reach = upper * c3 - lower * s2 + wrist + shoulder
    dr2 = -lower * c2
    dr3 = -upper * s3
    px = x + mx * c_th + reach * u_x
    py = y + mx * s_th + reach * u_y
    pz = -mh + cup - base_h + dr2 - upper * s3
    vec[V_EE, 0], vec[V_EE, 1], vec[V_EE, 2] = px, py, pz
    yaw_ee = th + myaw + q1 + q4
    fr = sc[S_TMP]
    _base_frames(x, y, c_th, s_th, fp, fr)
    J = sc[S_JEE]
    _base_columns(fr, px, py, pz, J, 6)
    sq2, cq3 = lower * s2, -upper * c3
    J[0, 2], J[0, 3], J[0, 4], J[0, 5] = -reach * u_y, dr2 * u_x, dr3 * u_x, 0.0
    J[1, 2], J[1, 3], J[1, 4], J[1, 5] = reach * u_x, dr2 * u_y, dr3 * u_y, 0.0
    J[2, 2], J[2, 3], J[2, 4], J[2, 5] = 0.0, sq2, cq3, 0.0
    for r in range(3, 5):
        for k in range(2, 6):
            J[r, k] = 0.0
    J[5, 2], J[5, 3], J[5, 4], J[5, 5] = 1.0, 0.0, 0.0, 1.0
    if points & (1 << POINT_BASE):
        vec[V_BASE, 0], vec[V_BASE, 1], vec[V_BASE, 2] = x, y, 0.0
        Jb = sc[S_JBASE]
        for r in range(3):
            for k in range(6):
                Jb[r, k] = 0.0
        Jb[0, 0], Jb[1, 0] = c_th, s_th
    if points & (1 << POINT_ARM_BASE):
        # arm_frame(q)[:3, 3]: base translation @ DH link 0 @ DH link 1, as 4 x 4 products
        gd = F_ROBOT + G_DH
        T = sc[S_A]
        L = sc[S_U]
        for r in range(4):
            for k in range(4):
                T[r, k] = 1.0 if r == k else 0.0
        T[0, 3], T[1, 3] = x, y
        tmp = sc[S_PINV]
        for i in range(2):
            d = fp[gd + 0] if i == 0 else fp[gd + 1] + 0.0
            ct, st = _dh_angle(i, c_th, s_th, fp)
            ca, sa = fp[gd + 6 + i], fp[gd + 8 + i]
            a = fp[gd + 4 + i]
            L[0, 0], L[0, 1], L[0, 2], L[0, 3] = ct, -st * ca, st * sa, a * ct
            L[1, 0], L[1, 1], L[1, 2], L[1, 3] = st, ct * ca, -ct * sa, a * st
            L[2, 0], L[2, 1], L[2, 2], L[2, 3] = 0.0, sa, ca, d
            L[3, 0], L[3, 1], L[3, 2], L[3, 3] = 0.0, 0.0, 0.0, 1.0
            for r in range(4):
                for k in range(4):
                    acc = 0.0
                    for m in range(4):
                        acc += T[r, m] * L[m, k]
                    tmp[r, k] = acc
            for r in range(4):
                for k in range(4):
                    T[r, k] = tmp[r, k]
        ax, ay, az = T[0, 3], T[1, 3], T[2, 3]
        vec[V_ARMB, 0], vec[V_ARMB, 1], vec[V_ARMB, 2] = ax, ay, az
        Ja = sc[S_JARMB]
        for r in range(3):
            for k in range(6):
                Ja[r, k] = 0.0
        _base_columns(fr, ax, ay, az, Ja, 3)
    return yaw_ee


@njit(**_JIT_INLINE)
def _arm_kinematics(q, fp, sc, points):
    """Cup position, yaw and Jacobian of the Swift Pro alone (``kinematics.swiftpro``)."""
    g = F_ROBOT
    lower, upper = fp[g + G_LOWER], fp[g + G_UPPER]
    shoulder, wrist = fp[g + G_SHOULDER], fp[g + G_WRIST]
    base_h, cup = fp[g + G_BASE_H], fp[g + G_CUP]
    q1, q2, q3 = q[0], q[1], q[2]
    vec = sc[S_VEC]
    r = upper * math.cos(q3) - lower * math.sin(q2) + wrist + shoulder
    z = cup - base_h - lower * math.cos(q2) - upper * math.sin(q3)
    vec[V_EE, 0], vec[V_EE, 1], vec[V_EE, 2] = r * math.cos(q1), r * math.sin(q1), z
    c1, s1 = math.cos(q1), math.sin(q1)
    dr2 = -lower * math.cos(q2)
    dr3 = -upper * math.sin(q3)
    J = sc[S_JEE]
    for i in range(6):
        for k in range(4):
            J[i, k] = 0.0
    J[0, 0], J[0, 1], J[0, 2] = -r * s1, dr2 * c1, dr3 * c1
    J[1, 0], J[1, 1], J[1, 2] = r * c1, dr2 * s1, dr3 * s1
    J[2, 1] = lower * math.sin(q2)
    J[2, 2] = -upper * math.cos(q3)
    J[5, 0] = 1.0
    J[5, 3] = 1.0
    if points & (1 << POINT_BASE):
        Jb = sc[S_JBASE]
        for i in range(3):
            vec[V_BASE, i] = 0.0
            for k in range(4):
                Jb[i, k] = 0.0
    return q[0] + q[3]


# ============================================================== tasks
@njit(**_JIT_INLINE)
def _point(sc, point):
    """(position row, Jacobian matrix) of a named point."""
    if point == POINT_EE:
        return sc[S_VEC, V_EE], sc[S_JEE]
    if point == POINT_BASE:
        return sc[S_VEC, V_BASE], sc[S_JBASE]
    return sc[S_VEC, V_ARMB], sc[S_JARMB]


@njit(**_JIT_INLINE)
def _obstacle_offset(sc, fp, fo, point, shape):
    p, _ = _point(sc, point)
    dx = p[0] - fp[fo + FT_EXTRA]
    dy = p[1] - fp[fo + FT_EXTRA + 1]
    dz = 0.0 if shape == SHAPE_CYLINDER else p[2] - fp[fo + FT_EXTRA + 2]
    return dx, dy, dz


@njit(**_JIT_INLINE)
def _activation(kind, q, ip, io, fp, fo, a, sc):
    """The task's activation for this step (set-based tasks: with hysteresis from ``a``)."""
    if kind == T_JOINT_LIMIT:
        qj = q[ip[io + IT_I0]]
        lower, upper = fp[fo + FT_EXTRA], fp[fo + FT_EXTRA + 1]
        alpha, delta = fp[fo + FT_EXTRA + 2], fp[fo + FT_EXTRA + 3]
        if a == 0.0:
            if qj >= upper - alpha:
                a = -1.0
            elif qj <= lower + alpha:
                a = 1.0
        elif (a < 0.0 and qj <= upper - delta) or (a > 0.0 and qj >= lower + delta):
            a = 0.0
        return a
    if kind == T_OBSTACLE:
        dx, dy, dz = _obstacle_offset(sc, fp, fo, ip[io + IT_I0], ip[io + IT_I1])
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        if a == 0.0 and d <= fp[fo + FT_EXTRA + 3]:
            a = 1.0
        elif a != 0.0 and d >= fp[fo + FT_EXTRA + 4]:
            a = 0.0
        return a
    return 1.0


@njit(**_JIT_INLINE)
def _error(kind, q, ip, io, wk, wt, yaw, sc):
    """The task's error into wk[wt + WT_ERR ...]."""
    e = wt + WT_ERR
    t = wt + WT_TARGET
    if kind == T_POSITION or kind == T_CONFIGURATION:  # noqa: SIM109 - (numba)
        p = sc[S_VEC, V_EE]
        for i in range(3):
            wk[e + i] = wk[t + i] - p[i]
        if kind == T_CONFIGURATION:
            wk[e + 3] = wrap_angle(wk[t + 3] - yaw)
    elif kind == T_ORIENTATION:
        wk[e] = wrap_angle(wk[t] - yaw)
    elif kind == T_JOINT_POSITION:
        wk[e] = wk[t] - q[ip[io + IT_I0]]
    elif kind == T_BASE_ORIENTATION:
        wk[e] = wrap_angle(wk[t] - q[2])
    else:  # set-based: the push direction
        wk[e] = 1.0


@njit(**_JIT_INLINE)
def _jacobian(kind, nv, ip, io, fp, fo, sc):
    """The task's Jacobian into the rows of sc[S_J]."""
    J = sc[S_J]
    Jee = sc[S_JEE]
    if kind == T_POSITION or kind == T_CONFIGURATION:  # noqa: SIM109 - (numba)
        for i in range(3):
            for k in range(nv):
                J[i, k] = Jee[i, k]
        if kind == T_CONFIGURATION:
            for k in range(nv):
                J[3, k] = Jee[5, k]
    elif kind == T_ORIENTATION:
        for k in range(nv):
            J[0, k] = Jee[5, k]
    elif kind == T_JOINT_POSITION or kind == T_JOINT_LIMIT:  # noqa: SIM109 - (numba)
        for k in range(nv):
            J[0, k] = 0.0
        J[0, ip[io + IT_I1]] = 1.0
    elif kind == T_BASE_ORIENTATION:
        for k in range(nv):
            J[0, k] = 0.0
        J[0, 1] = 1.0
    else:  # obstacle: n^T J_p
        dx, dy, dz = _obstacle_offset(sc, fp, fo, ip[io + IT_I0], ip[io + IT_I1])
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        if d > 1e-9:
            n0, n1, n2 = dx / d, dy / d, dz / d
        else:
            n0, n1, n2 = 1.0, 0.0, 0.0
        _, Jp = _point(sc, ip[io + IT_I0])
        for k in range(nv):
            J[0, k] = n0 * Jp[0, k] + n1 * Jp[1, k] + n2 * Jp[2, k]


# ============================================================== solve
@njit(**_JIT_INLINE)
def _damping2(s_min, damping, region_none, region):
    """``solver._damping2``: the squared damping of a task whose smallest singular value is
    ``s_min``."""
    lam2 = damping * damping
    if region_none or lam2 == 0.0 or s_min == 0.0:
        return lam2
    if s_min >= region:
        return 0.0
    t = s_min / region
    return lam2 * (1.0 - t * t)


@njit(**_JIT_INLINE)
def _min_eigenvalue3(A):
    """``solver._min_eigenvalue3``."""
    a00, a01, a02 = A[0, 0], A[0, 1], A[0, 2]
    a11, a12, a22 = A[1, 1], A[1, 2], A[2, 2]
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


@njit(**_JIT_INLINE)
def _positive_definite3(A, c):
    """Whether the symmetric 3 x 3 ``A - c I`` is positive definite (leading minors > 0),
    i.e. its smallest eigenvalue exceeds ``c``."""
    b00, b11, b22 = A[0, 0] - c, A[1, 1] - c, A[2, 2] - c
    a01, a02, a12 = A[0, 1], A[0, 2], A[1, 2]
    m2 = b00 * b11 - a01 * a01
    det = b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (
        a01 * a12 - b11 * a02)
    return b00 > 0.0 and m2 > 0.0 and det > 0.0


@njit(**_JIT_INLINE)
def _inverse3(A, shift, out):
    """``solver._inverse3``: inverse of ``A + shift I`` into ``out``; False where the
    reference returns None (not positive definite to working precision)."""
    if shift == math.inf:
        for i in range(3):
            for k in range(3):
                out[i, k] = 0.0
        return True
    a00, a01, a02 = A[0, 0] + shift, A[0, 1], A[0, 2]
    a11, a12, a22 = A[1, 1] + shift, A[1, 2], A[2, 2] + shift
    trace = a00 + a11 + a22
    k = 1.0
    if not (SAFE_LO <= trace <= SAFE_HI):
        if not math.isfinite(trace) or trace <= 0.0:
            return False
        e = math.frexp(trace)[1]
        k = math.ldexp(1.0, -e)
        a00, a01, a02, a11, a12, a22 = a00 * k, a01 * k, a02 * k, a11 * k, a12 * k, a22 * k
    c00, c01, c02 = a11 * a22 - a12 * a12, a02 * a12 - a01 * a22, a01 * a12 - a02 * a11
    c11, c12, c22 = a00 * a22 - a02 * a02, a01 * a02 - a00 * a12, a00 * a11 - a01 * a01
    det = a00 * c00 + a01 * c01 + a02 * c02
    t = trace * k
    if not det > 1e-30 * t * t * t:
        return False
    inv_det = k / det
    out[0, 0], out[0, 1], out[0, 2] = c00 * inv_det, c01 * inv_det, c02 * inv_det
    out[1, 0], out[1, 1], out[1, 2] = c01 * inv_det, c11 * inv_det, c12 * inv_det
    out[2, 0], out[2, 1], out[2, 2] = c02 * inv_det, c12 * inv_det, c22 * inv_det
    return True


@njit(**_JIT)
def _svd_rows(Jt, m, nv, R, G, sv):
    """SVD of the m x nv ``Jt`` by one-sided Jacobi rotations of its rows (Hestenes):
    ``R = G @ Jt`` with ``G`` orthogonal and the rows of ``R`` orthogonal, so that
    ``Jt = sum_i G[i]^T R[i]``; ``sv[i] = |R[i]|`` are the singular values (unsorted), the
    rows ``R[i] / sv[i]`` the right and the rows of ``G`` the left singular vectors."""
    for i in range(m):
        for c in range(nv):
            R[i, c] = Jt[i, c]
        for j in range(m):
            G[i, j] = 1.0 if i == j else 0.0
    for _sweep in range(60):
        rotated = False
        for p in range(m - 1):
            for r in range(p + 1, m):
                a = 0.0
                b = 0.0
                g = 0.0
                for c in range(nv):
                    a += R[p, c] * R[p, c]
                    b += R[r, c] * R[r, c]
                    g += R[p, c] * R[r, c]
                if g == 0.0 or abs(g) <= 1e-15 * math.sqrt(a) * math.sqrt(b):
                    continue
                rotated = True
                zeta = (b - a) / (2.0 * g)
                if abs(zeta) > 1e150:
                    t = 0.5 / zeta
                else:
                    t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                cs = 1.0 / math.sqrt(1.0 + t * t)
                sn = cs * t
                for c in range(nv):
                    x, y = R[p, c], R[r, c]
                    R[p, c] = cs * x - sn * y
                    R[r, c] = sn * x + cs * y
                for j in range(m):
                    x, y = G[p, j], G[r, j]
                    G[p, j] = cs * x - sn * y
                    G[r, j] = sn * x + cs * y
        if not rotated:
            break
    for i in range(m):
        acc = 0.0
        for c in range(nv):
            acc += R[i, c] * R[i, c]
        sv[i] = math.sqrt(acc)


@njit(**_JIT_INLINE)
def _jt_times(Jt, M, nv, out):
    """``out = Jt^T @ M`` for a 3 x nv ``Jt`` and a 3 x 3 ``M``."""
    for k in range(nv):
        for j in range(3):
            out[k, j] = Jt[0, k] * M[0, j] + Jt[1, k] * M[1, j] + Jt[2, k] * M[2, j]


@njit(**_JIT_INLINE)
def _inverses(m, nv, fp, region_none, sc, need_pinv, floor2):
    """``TaskPriority._inverses`` of sc[S_JT] (m x nv) into sc[S_DLS] and sc[S_PINV]
    (nv x m; the pseudo-inverse is only formed when ``need_pinv``: a later task needs the
    projector; directions with eigenvalue up to ``floor2`` are residue, as in the reference).
    Returns 1 when the pseudo-inverse exists (rank > 0), 0 when not, and -1
    when the reference rescales (a trace outside [2**-300, 2**300] that is not 0). For
    m > 1 the pseudo-inverse is not used (the projector is formed by :func:`_row_basis`),
    and 2 says that the closed form ran (full rank; no eigenvectors in sc[S_U])."""
    Jt = sc[S_JT]
    dls = sc[S_DLS]
    pinv = sc[S_PINV]
    tol = fp[F_RANK_TOL]
    tol2 = tol * tol
    damping, region = fp[F_DAMPING], fp[F_REGION]
    if m == 1:
        s2 = 0.0
        for k in range(nv):
            s2 += Jt[0, k] * Jt[0, k]
        if s2 <= floor2:  # residue: nothing to invert
            for k in range(nv):
                dls[k, 0] = 0.0
            return 0
        if not (SAFE_LO <= s2 <= SAFE_HI):
            if s2 != 0.0:
                return -1
            for k in range(nv):  # a zero Jacobian: zero inverses (as the reference)
                dls[k, 0] = 0.0
            return 0
        den = s2 + _damping2(math.sqrt(s2), damping, region_none, region)
        f = (1.0 / den) if den > tol2 else 0.0
        for k in range(nv):
            dls[k, 0] = Jt[0, k] * f
        if s2 > tol2:
            if need_pinv:
                g = 1.0 / s2
                for k in range(nv):
                    pinv[k, 0] = Jt[0, k] * g
            return 1
        return 0
    A = sc[S_A]
    for i in range(m):  # symmetric: the upper triangle, mirrored (the same sums)
        for j in range(i, m):
            acc = 0.0
            for k in range(nv):
                acc += Jt[i, k] * Jt[j, k]
            A[i, j] = acc
            A[j, i] = acc
    if m == 3:
        trace = A[0, 0] + A[1, 1] + A[2, 2]
    else:
        rest = 0.0
        for i in range(2, m):
            rest += A[i, i]
        trace = A[0, 0] + A[1, 1] + rest
    if not (SAFE_LO <= trace <= SAFE_HI):
        if trace != 0.0:
            return -1
        for k in range(nv):
            for i in range(m):
                dls[k, i] = 0.0
        return 0
    if m == 3:
        # The reference takes the smallest eigenvalue (acos and cos) for the closed form's
        # test and the damping. Where A - c I is positive definite for a c that settles
        # both (no damping above the region, or a constant one), that test is enough.
        thr = max(1e-9 * trace, tol2, floor2)
        if region_none or damping == 0.0:
            known = _positive_definite3(A, thr)
            lam2 = damping * damping
        else:
            known = region * region > thr and _positive_definite3(A, region * region)
            lam2 = 0.0
        if known:
            ev_min = thr + 1.0  # (stands for: above thr)
        else:
            ev_min = _min_eigenvalue3(A)
            lam2 = _damping2(math.sqrt(ev_min), damping, region_none, region)
        if ev_min > 1e-9 * trace and ev_min > tol2 and ev_min > floor2:
            inv = sc[S_U]
            inv_dls = sc[S_TMP]
            ok = _inverse3(A, 0.0, inv)
            ok_dls = ok if lam2 == 0.0 else _inverse3(A, lam2, inv_dls)
            if ok and ok_dls:
                _jt_times(Jt, inv if lam2 == 0.0 else inv_dls, nv, dls)
                return 2  # full rank: the projector's basis comes from the rows of Jt
    # The SVD of Jt (one-sided Jacobi, as the reference's LAPACK SVD): singular values
    # accurate to eps * |Jt| (those from the eigenvalues of Jt Jt^T only to eps * |Jt|**2 /
    # sigma), so the residue floor and the rank test see the same values in both.
    R = sc[S_A]  # rows: G @ Jt = sigma_i v_i^T
    G = sc[S_U]  # rows: u_i^T
    sv = sc[S_VEC, V_EVAL]
    _svd_rows(Jt, m, nv, R, G, sv)
    s_min = sv[0]
    for i in range(1, m):
        s_min = min(s_min, sv[i])
    lam2 = _damping2(s_min, damping, region_none, region)
    d_dls = sc[S_TMP, 0]
    d_pinv = sc[S_TMP, 1]
    any_keep = False
    for i in range(m):
        s2 = sv[i] * sv[i]
        den = s2 + lam2
        real = s2 > floor2  # (not residue)
        d_dls[i] = 1.0 / den if math.sqrt(den) > tol and real else 0.0
        if sv[i] > tol and real:
            d_pinv[i] = 1.0 / s2
            any_keep = True
        else:
            d_pinv[i] = 0.0
    # dls = sum_i v_i sigma_i / (sigma_i**2 + lambda**2) u_i^T = sum_i R_i^T d_i G_i
    for k in range(nv):
        for j in range(m):
            a_d = 0.0
            a_p = 0.0
            for i in range(m):
                v = R[i, k] * G[i, j]
                a_d += v * d_dls[i]
                a_p += v * d_pinv[i]
            dls[k, j] = a_d
            pinv[k, j] = a_p
    return 1 if any_keep else 0


@njit(**_JIT_HELPER)
def _row_basis(full, m, nv, sc, out, o, tol, floor2):
    """``solver.TaskPriority._row_basis``: an orthonormal basis of the row space of sc[S_JT]
    (m x nv) that its pseudo-inverse keeps, into the rows ``out[o:o + kept]``; returns
    ``kept``. From the rows of Jt when ``full`` (the closed form ran), else from the right
    singular vectors of :func:`_svd_rows` (rows of sc[S_A], singular values in
    sc[S_VEC, V_EVAL]) kept by the rank test and the residue floor; Gram-Schmidt twice (the
    projector is then accurate as the subspace is: ``pinv(Jt) @ Jt`` loses ``1/sigma**2``)."""
    Jt = sc[S_JT]
    R = sc[S_A]
    sv = sc[S_VEC, V_EVAL]
    kept = 0
    for jj in range(m):
        g = out[o + kept]
        if full:
            for c in range(nv):
                g[c] = Jt[jj, c]
        else:  # the kept right singular vectors (rows of R, sigma_i v_i^T)
            if not (sv[jj] > tol and sv[jj] * sv[jj] > floor2):
                continue
            for c in range(nv):
                g[c] = R[jj, c]
        for _ in range(2):
            for b in range(kept):
                qb = out[o + b]
                dot = 0.0
                for c in range(nv):
                    dot += qb[c] * g[c]
                for c in range(nv):
                    g[c] -= dot * qb[c]
        norm2 = 0.0
        for c in range(nv):
            norm2 += g[c] * g[c]
        if norm2 > 0.0:
            inv = 1.0 / math.sqrt(norm2)
            for c in range(nv):
                g[c] *= inv
            kept += 1
    return kept


@njit(**_JIT_HELPER)
def _flush(P, have_p, ppinv, pjbar, pending, nv, row):
    """``P -= ppinv @ pjbar`` (``P = I`` first unless ``have_p``), row by row: the inner
    loops run over contiguous columns (independent sums, each in the order j = 0, 1, ...)."""
    if not have_p:
        for i in range(nv):
            for k in range(nv):
                P[i, k] = 1.0 if i == k else 0.0
    for i in range(nv):
        a0 = ppinv[i, 0]
        for k in range(nv):
            row[k] = a0 * pjbar[0, k]
        for j in range(1, pending):
            a_j = ppinv[i, j]
            for k in range(nv):
                row[k] += a_j * pjbar[j, k]
        for k in range(nv):
            P[i, k] = P[i, k] - row[k]


@njit(_STEP_SIG, **_JIT)  # one specialisation, called by the single step and the batches
def _step(q, zeta, ip, fp, wk, wo, sc):
    """One controller step (``TaskPriority.step``): zeta into ``zeta``, the record and the
    new set-based state into the work row ``wk[wo:]``. Returns a status code."""
    nq, nv, nt = ip[I_NQ], ip[I_NV], ip[I_NTASKS]
    if q.shape[0] != nq:
        return BAD_SIZE
    for i in range(nq):
        if not math.isfinite(q[i]):
            return NOT_FINITE_Q
    weighted = ip[I_WEIGHTED] != 0
    region_none = ip[I_REGION] != 0
    if ip[I_ROBOT] == ROBOT_WHOLE:
        yaw = _whole_kinematics(q, fp, sc, ip[I_POINTS])
    else:
        yaw = _arm_kinematics(q, fp, sc, ip[I_POINTS])
    for k in range(nv):
        zeta[k] = 0.0
    P = sc[S_P]
    J = sc[S_J]
    Jbar = sc[S_JBAR]
    Jt = sc[S_JT]
    dls = sc[S_DLS]
    pinv = sc[S_PINV]
    ppinv = sc[S_PEND_PINV]
    pjbar = sc[S_PEND_JBAR]
    xdot = sc[S_VEC, V_XDOT]
    tmp = sc[S_VEC, V_TMP]
    w_isqrt = fp[F_W_ISQRT:F_W_ISQRT + nv]
    have_p = False
    solved = False  # a task has been solved (its zeta composed) in this step
    pending = 0  # rows of the projector's low-rank factors ppinv (nv x pending), pjbar
    changes = 0
    for t in range(nt):
        io = I_HEADER + t * I_STRIDE
        fo = F_HEADER + t * F_STRIDE
        wt = wo + t * W_STRIDE
        kind, m = ip[io + IT_TYPE], ip[io + IT_DIM]
        a_old = wk[wt + WT_ACT]
        a = _activation(kind, q, ip, io, fp, fo, a_old, sc)
        if a != a_old:
            changes += 1
        wk[wt + WT_ACT] = a
        _error(kind, q, ip, io, wk, wt, yaw, sc)
        for i in range(m):
            if not abs(wk[wt + WT_ERR + i]) < RANGE:
                return OUT_OF_RANGE
        if a == 0.0:
            continue
        if pending + m > 6:  # the factors' room is used up: into P (materialised)
            _flush(P, have_p, ppinv, pjbar, pending, nv, tmp)
            have_p = True
            pending = 0
        _jacobian(kind, nv, ip, io, fp, fo, sc)
        for i in range(m):
            v = fp[fo + FT_GAIN + i] * wk[wt + WT_ERR + i]
            if ip[io + IT_FF]:
                v = v + fp[fo + FT_FF + i]
            if a != 1.0:
                v = a * v
            xdot[i] = v
        # Jbar = J @ P_eff with P_eff = P - ppinv @ pjbar (P = I until materialised): the
        # projector is kept as its low-rank factors while they fit (``pending`` rows)
        if have_p:  # J @ P, row by row (independent sums over contiguous columns)
            for i in range(m):
                a0 = J[i, 0]
                for k in range(nv):
                    Jbar[i, k] = a0 * P[0, k]
                for j in range(1, nv):
                    a_j = J[i, j]
                    for k in range(nv):
                        Jbar[i, k] += a_j * P[j, k]
        else:
            for i in range(m):
                for k in range(nv):
                    Jbar[i, k] = J[i, k]
        if pending:  # - (J @ ppinv) @ pjbar
            for i in range(m):
                for j in range(pending):
                    acc = 0.0
                    for k in range(nv):
                        acc += J[i, k] * ppinv[k, j]
                    tmp[j] = acc
                for k in range(nv):
                    acc = 0.0
                    for j in range(pending):
                        acc += tmp[j] * pjbar[j, k]
                    Jbar[i, k] = Jbar[i, k] - acc
        for i in range(m):
            for k in range(nv):
                Jt[i, k] = Jbar[i, k] * w_isqrt[k] if weighted else Jbar[i, k]
        sum_abs = 0.0
        for i in range(m):
            sum_abs += abs(xdot[i])
            for k in range(nv):
                if not abs(Jt[i, k]) < RANGE_J:
                    return OUT_OF_RANGE
        if not sum_abs <= HUGE_VELOCITY:  # the reference composes normalised (or raises)
            return OUT_OF_RANGE
        # the reference's _residue_floor2 of the task's own (weighted) Jacobian
        ref2 = 0.0
        for i in range(m):
            for k in range(nv):
                v = J[i, k] * w_isqrt[k] if weighted else J[i, k]
                ref2 += v * v
        floor2 = RESIDUE * RESIDUE * ref2
        if not floor2 < FLOAT_MAX:
            floor2 = 0.0
        rank = _inverses(m, nv, fp, region_none, sc, t < nt - 1, floor2)
        if rank < 0:  # the reference rescales this Jacobian
            return OUT_OF_RANGE
        has_pinv = rank > 0 and t < nt - 1  # (the last task's is not formed)
        if weighted:
            for k in range(nv):
                for i in range(m):
                    dls[k, i] = w_isqrt[k] * dls[k, i]
                    if has_pinv and m == 1:
                        pinv[k, i] = w_isqrt[k] * pinv[k, i]
        if solved:
            for i in range(m):
                acc = 0.0
                for k in range(nv):
                    acc += J[i, k] * zeta[k]
                tmp[i] = xdot[i] - acc
            for k in range(nv):
                acc = 0.0
                for i in range(m):
                    acc += dls[k, i] * tmp[i]
                zeta[k] = zeta[k] + acc
        else:
            for k in range(nv):
                acc = 0.0
                for i in range(m):
                    acc += dls[k, i] * xdot[i]
                zeta[k] = acc
        solved = True
        if has_pinv and m == 1:  # the projector's new factors, for the later tasks
            for k in range(nv):
                ppinv[k, pending] = pinv[k, 0]
                pjbar[pending, k] = Jbar[0, k]
            pending += 1
        elif has_pinv:  # W^-1/2 Q Q^T W^1/2 from an orthonormal basis Q (as the reference)
            kept = _row_basis(rank == 2, m, nv, sc, pjbar, pending, fp[F_RANK_TOL], floor2)
            for j in range(pending, pending + kept):
                for k in range(nv):
                    v = pjbar[j, k]
                    if weighted:
                        ppinv[k, j] = w_isqrt[k] * v
                        pjbar[j, k] = v / w_isqrt[k]
                    else:
                        ppinv[k, j] = v
            pending += kept
    total = 0.0
    for k in range(nv):
        total += zeta[k]
    if not math.isfinite(total):  # the reference composes normalised
        return OUT_OF_RANGE
    # Algorithm 3
    s = 0.0
    for k in range(nv):
        r = abs(zeta[k]) * fp[F_INV_MAX + k]
        if r > s:
            s = r
    tail = wo + nt * W_STRIDE
    if s > 1.0:
        if s == math.inf:
            return OUT_OF_RANGE
        div = s * SCALE_MARGIN
        for k in range(nv):
            zeta[k] = zeta[k] / div
    else:
        s = 1.0
    wk[tail + W_SCALE] = s
    wk[tail + W_CHANGES] = changes
    for k in range(nv):
        if not math.isfinite(zeta[k]):
            return OUT_OF_RANGE
    return OK


@njit(**_JIT_INLINE)
def _step_changes(q, zeta, ip, fp, wk, wo, sc):
    """:func:`_step`, returning ``-status`` on failure and otherwise the number of
    set-based tasks whose activation changed (one number for the caller to test)."""
    st = _step(q, zeta, ip, fp, wk, wo, sc)
    if st != OK:
        return -st
    return int(wk[wo + ip[I_NTASKS] * W_STRIDE + W_CHANGES])




@njit(int64(_ANY_VEC, _VEC, _VEC), **_JIT)
def step_one(q, zeta, buf):
    """One step. ``buf`` holds everything else (three arguments: each one costs a call
    from Python about 0.1 us): ``fpar``, the work row (at ``ip[I_WORK]``), the bits of
    ``ipar``, the scratch, then three numbers: where ``ipar`` starts, its length and where
    the scratch starts. Returns ``-status`` on failure, else how many activations changed."""
    n = buf.shape[0]
    io, ni, so = int(buf[n - 3]), int(buf[n - 2]), int(buf[n - 1])
    ip = buf[io:io + ni].view(np.int64)
    sc = buf[so:so + S_COUNT * 36].reshape((S_COUNT, 6, 6))
    return _step_changes(q, zeta, ip, buf, buf, ip[I_WORK], sc)


@njit(**_JIT_INLINE)
def _run_block(Q, Z, ip, fp, W, sc, lo, hi):
    """Step robots ``lo .. hi-1`` (robot i: ``Q[i]``, work row ``W[i]``, into ``Z[i]``);
    per-robot status in ``W[i, tail + 2]``. Returns how many failed. (No reference counting
    here: the row views cost nothing.)"""
    tail = ip[I_NTASKS] * W_STRIDE + W_STATUS
    bad = 0
    for i in range(lo, hi):
        st = _step(Q[i], Z[i], ip, fp, W[i], 0, sc)
        W[i, tail] = st
        if st != OK:
            bad += 1
    return bad


@njit(**_JIT)  # compiled (or loaded from the cache) at its first call
def step_batch_serial(Q, Z, ip, fp, W, sc):
    """Step robot i with ``Q[i]`` and work row ``W[i]`` into ``Z[i]``, one after the other,
    with the scratch ``sc``. Per-robot status in ``W[i, tail + 2]``; returns how many robots
    failed."""
    return _run_block(Q, Z, ip, fp, W, sc, 0, Q.shape[0])


@njit(parallel=True, **_JIT_ALLOC)  # compiled (or loaded from the cache) at its first call
def step_batch_parallel(Q, Z, ip, fp, W, chunks):
    """:func:`step_batch_serial` over ``chunks`` contiguous blocks of robots in threads."""
    n = Q.shape[0]
    bad = np.zeros(chunks, dtype=np.int64)
    for c in prange(chunks):
        sc = np.empty((S_COUNT, 6, 6))
        bad[c] = _run_block(Q, Z, ip, fp, W, sc, c * n // chunks, (c + 1) * n // chunks)
    return bad.sum()
