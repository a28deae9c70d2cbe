"""The whole mobile manipulator: Kobuki base + uArm Swift Pro, world frame NED.

Configuration ``q = [x, y, theta, q1, q2, q3, q4]``, quasi-velocities
``zeta = [v, w, dq1, dq2, dq3, dq4]`` (``docs/reference.md``).

The base is modelled, as in the report's Table 2, by a DH chain of one revolute joint (the
yaw ``theta`` about the world z axis through the base centre, height offset
``-mount_height``) and one prismatic joint (forward translation, offset ``mount_x``). The
second DH frame is then exactly the arm frame ``A`` of eq. (13), and Algorithm 1 gives the
Jacobian columns of ``w`` (revolute) and ``v`` (prismatic) at any point.
"""

from __future__ import annotations

import math

import numpy as np

import taskprio.kinematics.swiftpro as arm_kinematics  # the module: see robots/swiftpro.py
from taskprio.kinematics.dh import DHChain, JointFrames
from taskprio.kinematics.unicycle import _integrate_unicycle
from taskprio.robots.model import JointLimits, RobotModel
from taskprio.robots.params import TURTLEBOT, TurtlebotParams
from taskprio.validation import short_repr

__all__ = ["TurtlebotSwiftPro"]


class TurtlebotSwiftPro(RobotModel):
    """Kinematics of the Turtlebot 2 + Swift Pro in the world frame (NED)."""

    points = ("ee", "base", "arm_base")
    has_base = True

    def __init__(self, params: TurtlebotParams = TURTLEBOT) -> None:
        self.params = params
        arm = params.arm
        self.nq, self.nv = 7, 6
        self.config_names = ("x", "y", "theta", *arm.joint_names)
        self.velocity_names = ("v", "w", *(f"d{n}" for n in arm.joint_names))
        self.arm_q_index = (3, 4, 5, 6)
        self.arm_v_index = (2, 3, 4, 5)
        self.joint_limits = JointLimits(np.array(arm.lower_limits), np.array(arm.upper_limits))
        self.max_velocity = params.max_velocity
        # Table 2 of the report: theta offset -pi/2 (arm frame yaw), d = -0.198 (height, NED),
        # alpha = -pi/2 turns z1 forward for the prismatic joint, alpha = +pi/2 turns it back.
        self.base_chain = DHChain(
            d=(-params.arm_mount_height, params.arm_mount_x),
            theta=(params.arm_mount_yaw, 0.0),
            a=(0.0, 0.0),
            alpha=(-math.pi / 2, math.pi / 2),
            revolute=(True, False),
        )
        self._frames_cache: tuple[tuple[float, float, float], JointFrames] | None = None

    # -------------------------------------------------------------- frames
    def arm_frame(self, q: object) -> np.ndarray:
        """Pose of the arm frame ``A`` in the world, 4 x 4 (eq. 13: ``W_T_R @ R_T_A``).

        ``ValueError`` for a bad ``q``.
        """
        return self._arm_frame(self.check_configuration(q))

    def base_pose(self, q: object) -> np.ndarray:
        """Pose of the base frame ``R`` (centre of the Kobuki on the floor), 4 x 4.

        ``ValueError`` for a bad ``q``.
        """
        x, y, th = self.check_configuration(q).tolist()[:3]
        c, s = math.cos(th), math.sin(th)
        T = np.eye(4)
        T[:2, :2] = [[c, -s], [s, c]]
        T[0, 3], T[1, 3] = x, y
        return T

    def _arm_frame(self, q: np.ndarray) -> np.ndarray:
        x, y, th = q.tolist()[:3]
        frames = self.base_chain.transforms((th, 0.0), base=np.array(_translation(x, y)))
        return frames[-1]

    # -------------------------------------------------------------- kinematics
    # Kernels on a checked q (RobotModel's public methods check it and call these).
    def _ee_position(self, q: np.ndarray) -> np.ndarray:
        """Cup tip in the world, eq. (10)-(12), m."""
        x, y, th, q1, q2, q3 = _floats(q, 6)
        arm = self.params.arm
        reach = (
            arm.upper_arm * math.cos(q3)
            - arm.lower_arm * math.sin(q2)
            + arm.wrist_offset
            + arm.shoulder_offset
        )
        mx, phi = self.params.arm_mount_x, th + self.params.arm_mount_yaw + q1
        return np.array(
            [
                x + mx * math.cos(th) + reach * math.cos(phi),
                y + mx * math.sin(th) + reach * math.sin(phi),
                -self.params.arm_mount_height
                + arm.cup_drop
                - arm.base_height
                - arm.lower_arm * math.cos(q2)
                - arm.upper_arm * math.sin(q3),
            ]
        )

    def _ee_yaw(self, q: np.ndarray) -> float:
        """``theta + mount_yaw + q1 + q4`` (``theta - pi/2 + q1 + q4``), rad, not wrapped."""
        _, _, th, q1, _, _, q4 = _floats(q, 7)
        return th + self.params.arm_mount_yaw + q1 + q4

    def _link_positions(self, q: np.ndarray) -> np.ndarray:
        """World points, 6 x 3: base centre (floor), arm base, shoulder, elbow, wrist, cup tip
        (appendix A, eq. 30-46)."""
        values = q.tolist()
        x, y, th = values[:3]
        arm_points = arm_kinematics._arm_link_positions(values[3:7], self.params.arm)
        pts = [np.array([x, y, 0.0])]
        pts += [self._arm_to_world(x, y, th, p) for p in arm_points]
        return np.array(pts)

    def _jacobian(self, q: np.ndarray) -> np.ndarray:
        """6 x 6 Jacobian of the cup for ``zeta = [v, w, dq1..dq4]``.

        Base columns from the DH chain (Algorithm 1) at the cup tip; arm columns are the
        arm's own Jacobian (eq. 5-7 differentiated, see
        :func:`~taskprio.kinematics.swiftpro.arm_ee_jacobian`) rotated into the world by the
        arm frame's yaw ``theta - pi/2``. Written on floats: this is the controller's hot path.
        """
        x, y, th, q1, q2, q3 = _floats(q, 6)
        arm = self.params.arm
        c1, s1 = math.cos(q1), math.sin(q1)
        reach = (
            arm.upper_arm * math.cos(q3)
            - arm.lower_arm * math.sin(q2)
            + arm.wrist_offset
            + arm.shoulder_offset
        )
        dr2 = -arm.lower_arm * math.cos(q2)
        dr3 = -arm.upper_arm * math.sin(q3)
        yaw = th + self.params.arm_mount_yaw
        c, s = math.cos(yaw), math.sin(yaw)
        u_x, u_y = c * c1 - s * s1, s * c1 + c * s1  # unit reach direction in the world
        mx = self.params.arm_mount_x
        p = (
            x + mx * math.cos(th) + reach * u_x,
            y + mx * math.sin(th) + reach * u_y,
            -self.params.arm_mount_height
            + arm.cup_drop
            - arm.base_height
            + dr2
            - arm.upper_arm * math.sin(q3),
        )
        # DH joint 1 is the yaw (w), joint 2 the forward translation (v).
        col_w, col_v = self.base_chain._columns(self._base_frames(x, y, th), p)
        sq2, cq3 = arm.lower_arm * math.sin(q2), -arm.upper_arm * math.cos(q3)
        return np.array(
            [
                [col_v[0], col_w[0], -reach * u_y, dr2 * u_x, dr3 * u_x, 0.0],
                [col_v[1], col_w[1], reach * u_x, dr2 * u_y, dr3 * u_y, 0.0],
                [col_v[2], col_w[2], 0.0, sq2, cq3, 0.0],
                [col_v[3], col_w[3], 0.0, 0.0, 0.0, 0.0],
                [col_v[4], col_w[4], 0.0, 0.0, 0.0, 0.0],
                [col_v[5], col_w[5], 1.0, 0.0, 0.0, 1.0],
            ]
        )

    def _point_position(self, q: np.ndarray, point: str) -> np.ndarray:
        if point == "ee":
            return self._ee_position(q)
        if point == "base":
            x, y = _floats(q, 2)
            return np.array([x, y, 0.0])
        return self._arm_frame(q)[:3, 3]

    def _point_jacobian(self, q: np.ndarray, point: str) -> np.ndarray:
        """Linear Jacobian (3 x 6) of ``"ee"``, ``"base"`` (centre on the floor) or
        ``"arm_base"``; base columns from Algorithm 1."""
        if point == "ee":
            return self._jacobian(q)[:3]
        x, y, th = _floats(q, 3)
        if point == "base":
            # Algorithm 1 at the base centre: the revolute column vanishes (the point is on
            # the yaw axis) and the prismatic one is the heading; tests check it equals the
            # general DH evaluation below.
            return np.array([[math.cos(th), 0.0, 0.0, 0.0, 0.0, 0.0],
                             [math.sin(th), 0.0, 0.0, 0.0, 0.0, 0.0],
                             [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]])
        col_w, col_v = self.base_chain._columns(
            self._base_frames(x, y, th), self._point_position(q, point).tolist()
        )
        return np.array([
            [col_v[0], col_w[0], 0.0, 0.0, 0.0, 0.0],
            [col_v[1], col_w[1], 0.0, 0.0, 0.0, 0.0],
            [col_v[2], col_w[2], 0.0, 0.0, 0.0, 0.0],
        ])

    def integrate(
        self, q: object, zeta: object, dt: float, method: str = "exact"
    ) -> np.ndarray:
        """Configuration after ``dt`` s (>= 0) at constant ``zeta``: the base follows the
        unicycle (``"exact"`` arc or ``"euler"`` eq. 25), the arm joints integrate linearly.

        Raises:
            ValueError: a bad ``q``, ``zeta``, ``dt`` or method, or a result too large to
                represent.
        """
        q, zeta, dt = self._check_step(q, zeta, dt)
        return self._integrate(q, zeta, dt, method)

    def _integrate(
        self, q: np.ndarray, zeta: np.ndarray, dt: float, method: str = "exact"
    ) -> np.ndarray:
        x, y, th, *arm = q.tolist()
        v, w, *rates = zeta.tolist()
        out = [*_integrate_unicycle(x, y, th, v, w, dt, method)]
        out += [a + r * dt for a, r in zip(arm, rates, strict=True)]
        if not all(map(math.isfinite, out[3:])):
            raise ValueError(
                f"integrating arm rates {short_repr(rates)} for dt={dt!r} s from "
                f"{short_repr(arm)} overflows (values too large to compute with)"
            )
        return np.array(out)

    # -------------------------------------------------------------- helpers
    def _base_frames(self, x: float, y: float, th: float) -> JointFrames:
        """DH frames of the base chain, remembered for the last base pose (the EE Jacobian
        and a base-point Jacobian of the same step share them)."""
        key = (x, y, th)
        cached = self._frames_cache
        if cached is not None and cached[0] == key:
            return cached[1]
        frames = self.base_chain._joint_frames((th, 0.0), _translation(x, y))
        self._frames_cache = (key, frames)
        return frames

    def _arm_to_world(self, x: float, y: float, th: float, a: np.ndarray) -> np.ndarray:
        """A point of the arm frame in the world (eq. 13 written out)."""
        p = self.params
        yaw = th + p.arm_mount_yaw
        c, s = math.cos(yaw), math.sin(yaw)
        return np.array(
            [
                x + p.arm_mount_x * math.cos(th) + c * a[0] - s * a[1],
                y + p.arm_mount_x * math.sin(th) + s * a[0] + c * a[1],
                -p.arm_mount_height + a[2],
            ]
        )


def _floats(q: np.ndarray, n: int) -> list[float]:
    """The first ``n`` entries of ``q`` as Python floats (one conversion, not n)."""
    return (q.tolist() if isinstance(q, np.ndarray) else [float(v) for v in q])[:n]


def _translation(x: float, y: float) -> list[list[float]]:
    """A 4 x 4 translation in the floor plane, as nested lists (what DHChain accepts)."""
    return [[1.0, 0.0, 0.0, x], [0.0, 1.0, 0.0, y], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
