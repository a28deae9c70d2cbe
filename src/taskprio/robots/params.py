"""Every physical parameter of the Turtlebot 2 (Kobuki) + uArm Swift Pro, in one place.

All values are SI (metres, radians, seconds). Frames follow ``docs/reference.md``:

* world frame ``W``: NED (x north/forward, y east/right, z **down**); a point above the
  floor has negative z.
* base frame ``R``: at the centre of the Kobuki on the floor, x forward, z down.
* arm frame ``A``: at the centre of the arm's base, ``ARM_MOUNT_X`` forward of the base
  centre and ``ARM_MOUNT_HEIGHT`` above the floor, yawed ``ARM_MOUNT_YAW`` from ``R``
  (eq. 13 of the report), z down.

The arm numbers are the report's eq. (4)-(7) converted from millimetres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["SWIFTPRO", "TURTLEBOT", "SwiftProParams", "TurtlebotParams"]


@dataclass(frozen=True)
class SwiftProParams:
    """Geometry and limits of the uArm Swift Pro (arm frame ``A``)."""

    #: Lower arm (shoulder to elbow), the 142 mm link of eq. (4), m.
    lower_arm: float = 0.142
    #: Upper arm (elbow to wrist), the 158.8 mm link of eq. (4), m.
    upper_arm: float = 0.1588
    #: Horizontal offset from the base axis to the shoulder joint, m.
    shoulder_offset: float = 0.0132
    #: Horizontal offset from the wrist to the suction cup axis, m.
    wrist_offset: float = 0.0565
    #: Height of the shoulder joint above the arm frame origin, m (108 mm).
    base_height: float = 0.108
    #: Vertical drop from the wrist to the tip of the suction cup, m (72.2 mm).
    cup_drop: float = 0.0722
    #: Joint names, in the order of the configuration vector.
    joint_names: tuple[str, ...] = ("q1", "q2", "q3", "q4")
    #: Lower joint limits, rad: q1, q4 in [-pi/2, pi/2]; q2, q3 in [-pi/2, 0.05].
    lower_limits: tuple[float, ...] = (-math.pi / 2, -math.pi / 2, -math.pi / 2, -math.pi / 2)
    #: Upper joint limits, rad.
    upper_limits: tuple[float, ...] = (math.pi / 2, 0.05, 0.05, math.pi / 2)
    #: Default joint speed limits for velocity scaling, rad/s (the report uses 1).
    max_joint_velocity: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)
    #: Home configuration of ``Adjust_EE``: q1 = +pi/2 points the arm along the base's x axis
    #: (q1 = 0 points it to the robot's left, q1 = -pi/2 backwards); this pose holds the cup
    #: forward and high, inside the joint limits and above the camera's view, rad.
    home: tuple[float, ...] = (1.3, -0.5, -0.4, 0.0)


@dataclass(frozen=True)
class TurtlebotParams:
    """Kobuki base and the mounting of the arm on it (base frame ``R``)."""

    #: Wheel radius, m (Kobuki driver parameter).
    wheel_radius: float = 0.035
    #: Distance between the wheel contact points, m (Kobuki driver parameter).
    wheel_separation: float = 0.230
    #: Forward offset of the arm frame from the base centre, m (50.7 mm).
    arm_mount_x: float = 0.0507
    #: Height of the arm frame above the floor, m (z = -0.198 in NED).
    arm_mount_height: float = 0.198
    #: Yaw of the arm frame relative to the base frame, rad (eq. 13).
    arm_mount_yaw: float = -math.pi / 2
    #: Radius of the Kobuki body, m.
    body_radius: float = 0.177
    #: Default speed limits for velocity scaling: forward speed m/s, yaw rate rad/s.
    #: The spec sheet allows 0.7 m/s and pi rad/s; these leave margin for wheel slip.
    max_linear_velocity: float = 0.5
    max_angular_velocity: float = 1.5
    #: Acceleration limits of the base for local planning (DWA): forward m/s^2, yaw rad/s^2.
    #: Close to the Kobuki velocity smoother's defaults (0.3 m/s^2, 3.5 rad/s^2), a little
    #: more forward so a 0.5 m/s drive still brakes within about 0.3 m.
    max_linear_acceleration: float = 0.4
    max_angular_acceleration: float = 3.0
    #: Platform on the back of the base where objects are placed (task F), in ``R``:
    #: centre x (m, negative = behind the centre) and top surface height above the floor (m).
    #: 0.22 m behind the arm's axis the cup reaches 0.11-0.33 m above the floor, enough to
    #: put a 0.12 m box on it. ``platform_y`` (m, negative = left) keeps it off the q1 = -pi/2
    #: joint limit (directly behind the arm).
    platform_x: float = -0.17
    platform_y: float = -0.045
    platform_height: float = 0.13
    platform_size: tuple[float, float] = (0.10, 0.16)
    #: Camera (RealSense D435i colour) pose in ``R``: x forward, z up height, pitch down (rad).
    camera_x: float = 0.12
    camera_height: float = 0.10
    camera_pitch: float = 0.25
    camera_width: int = 640
    camera_height_px: int = 480
    camera_fovy_deg: float = 42.0
    #: Lidar (RPLidar A2) in ``R``: position forward, height above floor (m), range (m), rays.
    lidar_x: float = -0.02
    lidar_height: float = 0.30
    lidar_range: tuple[float, float] = (0.15, 12.0)
    lidar_rays: int = 360
    arm: SwiftProParams = field(default_factory=SwiftProParams)

    @property
    def max_velocity(self) -> np.ndarray:
        """Default per-DOF speed limits for ``zeta = [v, w, dq1..dq4]``."""
        return np.array(
            [self.max_linear_velocity, self.max_angular_velocity, *self.arm.max_joint_velocity]
        )

    @property
    def footprint_circles(self) -> tuple[tuple[float, float, float], ...]:
        """The base's footprint covered by discs, rows ``(x, y, radius)`` in ``R``, m: the
        body disc, then the platform rectangle covered by two discs (each through the
        corners of one half, split along its longer side). Local planning (DWA) and the
        base-clearance task check these against obstacle points."""
        hx, hy = 0.5 * self.platform_size[0], 0.5 * self.platform_size[1]
        px, py = self.platform_x, self.platform_y
        if hy >= hx:
            centres = [(px, py - hy / 2), (px, py + hy / 2)]
            r = math.hypot(hx, hy / 2)
        else:
            centres = [(px - hx / 2, py), (px + hx / 2, py)]
            r = math.hypot(hx / 2, hy)
        return ((0.0, 0.0, self.body_radius), *((cx, cy, r) for cx, cy in centres))


#: The uArm Swift Pro of the report.
SWIFTPRO = SwiftProParams()
#: The Turtlebot 2 + Swift Pro of the report.
TURTLEBOT = TurtlebotParams()
