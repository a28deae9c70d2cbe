"""Memory layout shared by the packer (Python) and the kernels (numba): a copy of the
constants at the top of ``kernels.py``, importable without numba (a test checks both agree).
"""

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
