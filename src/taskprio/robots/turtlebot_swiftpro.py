"""The whole mobile manipulator: Kobuki base + uArm Swift Pro, world frame NED.

Configuration ``q = [x, y, theta, q1, q2, q3, q4]``, quasi-velocities
``zeta = [v, w, dq1, dq2, dq3, dq4]`` (``shared/REFERENCE.md``).

The base is modelled, as in the report's Table 2, by a DH chain of one revolute joint (the
yaw ``theta`` about the world z axis through the base centre, height offset
``-mount_height``) and one prismatic joint (forward translation, offset ``mount_x``). The
second DH frame is then exactly the arm frame ``A`` of eq. (13), and Algorithm 1 gives the
Jacobian columns of ``w`` (revolute) and ``v`` (prismatic) at any point.
"""

from __future__ import annotations

import math

import numpy as np

from taskprio.kinematics.dh import DHChain
from taskprio.kinematics.swiftpro import arm_ee_jacobian, arm_ee_position, arm_link_positions
from taskprio.kinematics.unicycle import integrate_unicycle
from taskprio.robots.model import JointLimits, RobotModel
from taskprio.robots.params import TURTLEBOT, TurtlebotParams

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

    # -------------------------------------------------------------- frames
    def arm_frame(self, q: np.ndarray) -> np.ndarray:
        """Pose of the arm frame ``A`` in the world, 4 x 4 (eq. 13: ``W_T_R @ R_T_A``)."""
        return self.base_chain.forward((q[2], 0.0), base=_translation(q[0], q[1]))

    def base_pose(self, q: np.ndarray) -> np.ndarray:
        """Pose of the base frame ``R`` (centre of the Kobuki on the floor), 4 x 4."""
        c, s = math.cos(q[2]), math.sin(q[2])
        T = np.eye(4)
        T[:2, :2] = [[c, -s], [s, c]]
        T[0, 3], T[1, 3] = q[0], q[1]
        return T

    # -------------------------------------------------------------- kinematics
    def ee_position(self, q: np.ndarray) -> np.ndarray:
        """Cup tip in the world, eq. (10)-(12), m."""
        x, y, th = float(q[0]), float(q[1]), float(q[2])
        a = arm_ee_position(q[3:7], self.params.arm)
        return self._arm_to_world(x, y, th, a)

    def ee_yaw(self, q: np.ndarray) -> float:
        """``theta + mount_yaw + q1 + q4`` (``theta - pi/2 + q1 + q4``), rad, not wrapped."""
        return float(q[2]) + self.params.arm_mount_yaw + float(q[3]) + float(q[6])

    def link_positions(self, q: np.ndarray) -> np.ndarray:
        """World points, 6 x 3: base centre (floor), arm base, shoulder, elbow, wrist, cup tip
        (appendix A, eq. 30-46)."""
        x, y, th = float(q[0]), float(q[1]), float(q[2])
        arm_points = arm_link_positions(q[3:7], self.params.arm)
        pts = [np.array([x, y, 0.0])]
        pts += [self._arm_to_world(x, y, th, p) for p in arm_points]
        return np.array(pts)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """6 x 6 Jacobian of the cup for ``zeta = [v, w, dq1..dq4]``.

        Base columns from the DH chain (Algorithm 1) at the cup tip; arm columns are the
        arm's own Jacobian rotated into the world.
        """
        J = np.empty((6, 6))
        p = self.ee_position(q)
        J[:, :2] = self._base_columns(q, p)
        yaw = float(q[2]) + self.params.arm_mount_yaw
        J_arm = arm_ee_jacobian(q[3:7], self.params.arm)
        c, s = math.cos(yaw), math.sin(yaw)
        # Rotation about z by the arm frame's yaw, applied to linear and angular rows.
        J[0, 2:] = c * J_arm[0] - s * J_arm[1]
        J[1, 2:] = s * J_arm[0] + c * J_arm[1]
        J[2, 2:] = J_arm[2]
        J[3, 2:] = c * J_arm[3] - s * J_arm[4]
        J[4, 2:] = s * J_arm[3] + c * J_arm[4]
        J[5, 2:] = J_arm[5]
        return J

    def point_position(self, q: np.ndarray, point: str) -> np.ndarray:
        self._check_point(point)
        if point == "ee":
            return self.ee_position(q)
        if point == "base":
            return np.array([float(q[0]), float(q[1]), 0.0])
        return self.arm_frame(q)[:3, 3]

    def point_jacobian(self, q: np.ndarray, point: str) -> np.ndarray:
        """Linear Jacobian (3 x 6) of ``"ee"``, ``"base"`` (centre on the floor) or
        ``"arm_base"``; base columns from Algorithm 1."""
        if point == "ee":
            return self.jacobian(q)[:3]
        J = np.zeros((3, 6))
        J[:, :2] = self._base_columns(q, self.point_position(q, point))[:3]
        return J

    def integrate(
        self, q: np.ndarray, zeta: np.ndarray, dt: float, method: str = "exact"
    ) -> np.ndarray:
        """Configuration after ``dt`` s at constant ``zeta``: the base follows the unicycle
        (``"exact"`` arc or ``"euler"`` eq. 25), the arm joints integrate linearly."""
        if not math.isfinite(dt) or dt < 0:
            raise ValueError(f"time step dt must be finite and >= 0, got {dt}")
        q = np.asarray(q, dtype=float)
        out = np.empty(7)
        out[:3] = integrate_unicycle(q[:3], float(zeta[0]), float(zeta[1]), dt, method)
        out[3:] = q[3:] + np.asarray(zeta[2:], dtype=float) * dt
        return out

    # -------------------------------------------------------------- helpers
    def _base_columns(self, q: np.ndarray, point: np.ndarray) -> np.ndarray:
        """Columns ``[v, w]`` (6 x 2) at ``point`` from the DH chain; DH joint 1 is the
        revolute yaw (``w``), joint 2 the prismatic forward motion (``v``)."""
        J_dh = self.base_chain.jacobian((q[2], 0.0), base=_translation(q[0], q[1]), point=point)
        return J_dh[:, ::-1]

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


def _translation(x: float, y: float) -> np.ndarray:
    T = np.eye(4)
    T[0, 3], T[1, 3] = x, y
    return T
