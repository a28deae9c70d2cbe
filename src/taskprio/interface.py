"""The one robot interface that controllers and missions use.

A simulator (kinematic or MuJoCo) and, later, the real robot through ROS implement
:class:`RobotInterface`. Missions never touch a simulator directly: they read joint states,
send velocity commands, switch the suction cup and read sensors through this class.

Commands are checked here, once, for every implementation: a non-finite value raises
:class:`CommandError` (nothing is sent), an out-of-limit value is clipped to its limit and
counted in :attr:`RobotInterface.clipped_commands`.

Frames: the world frame is NED (z down), the base frame ``R`` has x forward and z down,
see :mod:`taskprio.robots.params`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from taskprio.kinematics.unicycle import wheel_speeds
from taskprio.robots.params import TURTLEBOT, TurtlebotParams
from taskprio.validation import check_vector, short_repr

__all__ = [
    "CameraInfo",
    "CommandError",
    "LaserScan",
    "NotAvailableError",
    "RobotFaultError",
    "RobotInterface",
]


_WHEELS = ("left", "right")
_PLAIN_FLOATS = (float, np.float64)
_ARM_RATES = ("dq1", "dq2", "dq3", "dq4")
#: The public command methods that :meth:`RobotInterface.command_zeta` goes through.
_COMMAND_METHODS = ("command_wheel_velocities", "command_base_velocity",
                    "command_arm_velocities")


class CommandError(ValueError):
    """A command was rejected (wrong shape or non-finite); nothing was sent."""


class NotAvailableError(RuntimeError):
    """The robot does not offer this sensor or quantity (e.g. ground truth on a real robot)."""


class RobotFaultError(RuntimeError):
    """The robot reports a fault while it runs: a driver error, a sensor that went away, an
    emergency stop. An implementation raises it (or a subclass) from any method; a mission
    run then stops the robot and ends with a named failure, ``"robot fault (<class>):
    <message>; stop commanded"``
    (:func:`~taskprio.missions.run_mission` returns; it does not raise)."""


@dataclass(frozen=True)
class CameraInfo:
    """Pinhole intrinsics and mounting of the colour camera.

    Attributes:
        width, height: image size in pixels.
        K: 3 x 3 intrinsic matrix (OpenCV convention: x right, y down, z forward optical).
        dist: distortion coefficients (zeros for the simulated camera).
        base_T_camera: 4 x 4 pose of the optical frame in the base frame ``R`` (NED-like:
            x forward, y right, z down), so ``p_R = base_T_camera @ p_cam``.
    """

    width: int
    height: int
    K: np.ndarray
    dist: np.ndarray
    base_T_camera: np.ndarray


@dataclass(frozen=True)
class LaserScan:
    """A planar scan. Angles are about the base z axis (down), so positive angles point to
    the robot's right (NED convention), measured from the base's forward axis.

    ``ranges`` holds ``inf`` where nothing was hit within ``range_max``.
    """

    angle_min: float
    angle_increment: float
    ranges: np.ndarray
    range_min: float
    range_max: float
    time: float

    @property
    def angles(self) -> np.ndarray:
        """Angle of every ray, rad."""
        return self.angle_min + self.angle_increment * np.arange(len(self.ranges))


class RobotInterface(ABC):
    """What a controller or a mission may do with a Turtlebot 2 + Swift Pro.

    Subclasses implement the ``_apply_*`` and sensor methods; the public command methods
    here validate, clip and count before calling them.
    """

    #: True for simulators: ground truth is available.
    is_simulated: bool = True
    #: Whether :meth:`command_zeta` may go straight to the ``_apply_*`` hooks: only where
    #: the public command methods are this class's own (set for every subclass).
    _zeta_shortcut: bool = True

    def __init_subclass__(cls, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        cls._zeta_shortcut = all(
            getattr(cls, name) is getattr(RobotInterface, name)
            for name in _COMMAND_METHODS)

    def __init__(
        self,
        params: TurtlebotParams = TURTLEBOT,
        max_wheel_speed: float = 20.0,
        max_joint_speed: float = 2.0,
    ) -> None:
        self.params = params
        #: Largest accepted wheel speed, rad/s (0.7 m/s spec / 0.035 m = 20 rad/s).
        self.max_wheel_speed = float(max_wheel_speed)
        #: Largest accepted arm joint speed, rad/s.
        self.max_joint_speed = float(max_joint_speed)
        #: Number of command values that were clipped to a limit since start.
        self.clipped_commands = 0
        self._last_wheel_command = np.zeros(2)
        self._last_arm_command = np.zeros(4)
        #: The pump's state: set by :meth:`set_suction` once the switch took effect.
        self._suction = False

    # ------------------------------------------------------------------ clock
    @property
    @abstractmethod
    def time(self) -> float:
        """Current time of the robot's clock, s (simulated time for simulators)."""

    @abstractmethod
    def advance(self, dt: float) -> None:
        """Let ``dt`` seconds pass with the current commands (simulate, or wait)."""

    # ------------------------------------------------------------------ joint states
    @abstractmethod
    def arm_joint_positions(self) -> np.ndarray:
        """Arm joints ``q1..q4``, rad, shape (4,)."""

    @abstractmethod
    def arm_joint_velocities(self) -> np.ndarray:
        """Arm joint rates, rad/s, shape (4,)."""

    @abstractmethod
    def wheel_joint_positions(self) -> np.ndarray:
        """Wheel angles ``[left, right]``, rad (positive rolls the robot forward)."""

    @abstractmethod
    def wheel_joint_velocities(self) -> np.ndarray:
        """Wheel rates ``[left, right]``, rad/s."""

    # ------------------------------------------------------------------ commands
    def command_wheel_velocities(self, left: float, right: float) -> None:
        """Command wheel speeds, rad/s (positive rolls forward). Clipped to
        ``max_wheel_speed``; non-finite values raise :class:`CommandError`."""
        cmd = self._check("wheel velocity command", [left, right], _WHEELS, self.max_wheel_speed)
        self._last_wheel_command = cmd
        self._apply_wheel_velocities(cmd)

    def command_base_velocity(self, v: float, w: float) -> None:
        """Command the base forward speed ``v`` (m/s) and yaw rate ``w`` (rad/s, about the
        world z axis, down). Converted to wheel speeds with the wheel radius and separation."""
        if (type(v) in _PLAIN_FLOATS and type(w) in _PLAIN_FLOATS
                and math.isfinite(v) and math.isfinite(w)):
            v, w = float(v), float(w)  # every tick: no vector to build
        else:
            v, w = self._check("base velocity command", [v, w], ("v", "w"), math.inf).tolist()
        left, right = wheel_speeds(v, w, self.params.wheel_radius, self.params.wheel_separation)
        if not (math.isfinite(left) and math.isfinite(right)):
            raise CommandError(f"base velocity command [v, w] = {short_repr([v, w])} is too "
                               "large: its wheel speeds overflow")
        self.command_wheel_velocities(left, right)

    def command_arm_velocities(self, dq: np.ndarray) -> None:
        """Command arm joint rates ``dq1..dq4``, rad/s. Clipped to ``max_joint_speed``."""
        cmd = self._check("arm velocity command", dq, _ARM_RATES, self.max_joint_speed)
        self._last_arm_command = cmd
        self._apply_arm_velocities(cmd)

    def command_zeta(self, zeta: np.ndarray) -> None:
        """Command the quasi-velocities ``[v, w, dq1..dq4]`` of the whole robot at once.

        Every tick: a float64 array of six finite values whose wheel speeds and joint rates
        are within the limits goes straight to the ``_apply_*`` hooks, with the very
        commands of the general way (nothing to clip or refuse); anything else, or a
        subclass that overrides a public command method, goes through
        :meth:`command_base_velocity` and :meth:`command_arm_velocities`.
        """
        if type(zeta) is np.ndarray and zeta.dtype == np.float64 and zeta.shape == (6,) \
                and self._zeta_shortcut:
            v, w, *dq = zeta.tolist()
            p = self.params
            left, right = wheel_speeds(v, w, p.wheel_radius, p.wheel_separation)
            wheel_limit, joint_limit = self.max_wheel_speed, self.max_joint_speed
            if (math.isfinite(v + w + left + right + sum(dq))
                    and abs(left) <= wheel_limit and abs(right) <= wheel_limit
                    and all(abs(rate) <= joint_limit for rate in dq)):
                wheels, arm = np.array([left, right]), np.array(dq)
                self._last_wheel_command = wheels
                self._apply_wheel_velocities(wheels)
                self._last_arm_command = arm
                self._apply_arm_velocities(arm)
                return
        z = self._check("zeta command", zeta, ("v", "w", *_ARM_RATES), math.inf)
        self.command_base_velocity(z[0], z[1])
        self.command_arm_velocities(z[2:])

    def stop(self) -> None:
        """Zero every velocity command."""
        self.command_wheel_velocities(0.0, 0.0)
        self.command_arm_velocities(np.zeros(4))

    @property
    def last_wheel_command(self) -> np.ndarray:
        """The wheel speeds last sent (after clipping), rad/s."""
        return self._last_wheel_command.copy()

    @property
    def last_arm_command(self) -> np.ndarray:
        """The arm joint rates last sent (after clipping), rad/s."""
        return self._last_arm_command.copy()

    def _check(
        self, what: str, values: object, names: tuple[str, ...], limit: float
    ) -> np.ndarray:
        """``values`` as a new finite float vector (one entry per name), clipped to
        ``±limit`` (counted in :attr:`clipped_commands`); :class:`CommandError` otherwise."""
        if (type(values) is list and len(values) == len(names)
                and all(type(v) in _PLAIN_FLOATS for v in values)
                and math.isfinite(sum(values))):
            arr = np.array(values)  # a list of finite floats (every tick): no checks needed
        else:
            arr = check_vector(what, values, len(names), names, error=CommandError)
            if arr is values or arr.base is not None:  # the caller's array, or a view of it
                arr = arr.copy()
        if math.isfinite(limit):
            # A few values: Python floats are cheaper than numpy reductions (every tick).
            over = sum(abs(v) > limit for v in arr.tolist())
            if over:
                self.clipped_commands += over
                arr = np.clip(arr, -limit, limit)
        return arr

    # The hooks get a new float64 array, finite and within the limits, that no caller
    # keeps a reference to (it is also :attr:`last_wheel_command`'s or
    # :attr:`last_arm_command`'s): a hook may keep it, and must not change it.
    @abstractmethod
    def _apply_wheel_velocities(self, wheel_speeds: np.ndarray) -> None:
        """Send checked wheel speeds ``[left, right]`` (rad/s) to the actuators."""

    @abstractmethod
    def _apply_arm_velocities(self, dq: np.ndarray) -> None:
        """Send checked arm joint rates (rad/s) to the actuators."""

    # ------------------------------------------------------------------ suction cup
    @abstractmethod
    def set_suction(self, on: bool) -> None:
        """Switch the vacuum pump on or off (and set ``self._suction`` once it is)."""

    @property
    def suction_on(self) -> bool:
        """Whether the pump is on: as :meth:`set_suction` last switched it."""
        return self._suction

    @property
    @abstractmethod
    def held_object(self) -> str | None:
        """Name of the object attached to the cup, or ``None``."""

    @property
    def object_held(self) -> bool:
        """Whether an object is attached to the cup."""
        return self.held_object is not None

    # ------------------------------------------------------------------ sensors
    def camera_info(self) -> CameraInfo:
        """Intrinsics and mounting of the colour camera."""
        raise NotAvailableError(f"{type(self).__name__} has no camera")

    def camera_image(self) -> np.ndarray:
        """A colour image, ``height x width x 3`` uint8 RGB, rendered or captured now."""
        raise NotAvailableError(f"{type(self).__name__} has no camera")

    def depth_image(self) -> np.ndarray:
        """A depth image of the colour camera now, ``height x width`` float32 metres.

        Each pixel holds the depth **along the optical axis** (the optical frame's z of the
        point it sees, not the range along the ray), aligned pixel for pixel with
        :meth:`camera_image` (the same :meth:`camera_info`); ``NaN`` where the camera sees
        nothing (beyond its range). The default raises :class:`NotAvailableError`: a
        mission then works without it (the lidar and identified markers only)."""
        raise NotAvailableError(f"{type(self).__name__} has no depth camera")

    def lidar_scan(self) -> LaserScan:
        """A 360-degree planar scan from the lidar."""
        raise NotAvailableError(f"{type(self).__name__} has no lidar")

    # ------------------------------------------------------------------ ground truth
    def ground_truth_pose(self) -> np.ndarray:
        """**Simulator only.** True base pose ``[x, y, theta]`` in the world (NED)."""
        raise NotAvailableError(f"{type(self).__name__} has no ground truth")

    def object_position(self, name: str) -> np.ndarray:
        """**Simulator only.** True centre of object ``name`` in the world (NED, m)."""
        raise NotAvailableError(f"{type(self).__name__} has no ground truth")

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release resources (renderers, connections)."""
