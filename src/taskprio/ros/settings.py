"""The ``[ros]`` section of a scenario: topic names, joint names and watchdog settings.

Every ROS name the adapter uses is a key here, with the University of Girona course
stack's name as its default, so a robot or simulator with other names is served by
remapping in the scenario file instead of in code::

    [ros]
    joint_states_topic = "/robot/joint_states"
    wheel_command_topic = "/robot/wheels/cmd"
    state_timeout_s = 0.2          # watchdog: joint states older than this stop the robot

This module does not import ``rospy``: the section is checked wherever a scenario is read.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from taskprio.validation import short_repr

__all__ = ["RosSettings", "RosSettingsError", "load_ros_settings", "parse_ros_section"]


class RosSettingsError(ValueError):
    """A bad ``[ros]`` key or value; the message names the file, the key and the value."""


@dataclass(frozen=True)
class RosSettings:
    """ROS names and safety settings of :class:`~taskprio.ros.RosRobot` and the sim node.

    Topics (message types in brackets; * marks the ones a robot must serve):

    Attributes:
        joint_states_topic: * [sensor_msgs/JointState] arm and wheel joints (rad, rad/s),
            merged by joint name (arm and wheels may come in separate messages).
        arm_command_topic: * [std_msgs/Float64MultiArray] arm joint rates dq1..dq4, rad/s.
        wheel_command_topic: * [std_msgs/Float64MultiArray] wheel speeds [left, right],
            rad/s (positive rolls forward).
        pump_service: * [std_srvs/SetBool] switches the vacuum pump.
        lidar_topic: [sensor_msgs/LaserScan] the RPLidar.
        camera_image_topic: [sensor_msgs/Image] RealSense colour image (rgb8 or bgr8).
        camera_info_topic: [sensor_msgs/CameraInfo] its intrinsics.
        depth_image_topic: [sensor_msgs/Image] depth aligned to the colour image (16UC1
            millimetres as the RealSense driver's ``aligned_depth_to_color``, or 32FC1
            metres); optional: without it mission I sees low obstacles only as markers.
        ground_truth_topic: [nav_msgs/Odometry] true base pose in the world (NED),
            simulators only.
        objects_topic: [tf2_msgs/TFMessage] true object positions, one transform per
            object (``child_frame_id`` = its name), taskprio's simulator only.
        held_object_topic: [std_msgs/String] name of the object on the cup ("" = none),
            taskprio's simulator only; without it a pump that is on counts as holding.
        state_namespace: where the mission publishes its own state (task errors, ...).
        arm_joint_names, wheel_joint_names: joint names in the joint states.
        lidar_z_up: the scan follows ROS's convention (angles counter-clockwise about an
            up axis); ``false`` for a lidar frame with z down (angles already clockwise).
        startup_timeout_s: how long to wait for each required topic or service at start.
        state_timeout_s: watchdog: zero velocities when joint states are older, s.
        period_margin_s: watchdog: zero velocities when no command came for one control
            period plus this margin, s.
        pump_off_on_abort: switch the pump off when the mission aborts (default: leave it
            as it is, so a carried object is not dropped).
        command_timeout_s: ``taskprio ros sim`` only: the simulated robot stops when no
            command arrived for this long (like the Kobuki driver's own timeout), s.
    """

    joint_states_topic: str = "/turtlebot/joint_states"
    arm_command_topic: str = "/turtlebot/swiftpro/joint_velocity_controller/command"
    wheel_command_topic: str = "/turtlebot/kobuki/commands/wheel_velocities"
    pump_service: str = "/turtlebot/swiftpro/vacuum_gripper/set_pump"
    lidar_topic: str = "/turtlebot/kobuki/sensors/rplidar"
    camera_image_topic: str = "/turtlebot/kobuki/sensors/realsense/color/image_color"
    camera_info_topic: str = "/turtlebot/kobuki/sensors/realsense/color/camera_info"
    depth_image_topic: str = (
        "/turtlebot/kobuki/sensors/realsense/aligned_depth_to_color/image_raw")
    ground_truth_topic: str = "/turtlebot/kobuki/odom_ground_truth"
    objects_topic: str = "/taskprio_sim/objects"
    held_object_topic: str = "/taskprio_sim/held_object"
    state_namespace: str = "/taskprio"
    arm_joint_names: tuple[str, ...] = tuple(f"swiftpro/joint{i}" for i in range(1, 5))
    wheel_joint_names: tuple[str, ...] = ("turtlebot/kobuki/wheel_left_joint",
                                          "turtlebot/kobuki/wheel_right_joint")
    lidar_z_up: bool = True
    startup_timeout_s: float = 5.0
    state_timeout_s: float = 0.2
    period_margin_s: float = 0.05
    pump_off_on_abort: bool = False
    command_timeout_s: float = 0.5


_NAME_KEYS = {f.name for f in fields(RosSettings) if f.name.endswith(("_topic", "_service"))
              or f.name == "state_namespace"}
_TIME_KEYS = {"startup_timeout_s", "state_timeout_s", "period_margin_s", "command_timeout_s"}
_BOOL_KEYS = {"lidar_z_up", "pump_off_on_abort"}
_JOINT_KEYS = {"arm_joint_names": 4, "wheel_joint_names": 2}


def _valid_name(name: str) -> bool:
    """A global ROS graph name: ``/`` then tokens of letters, digits and ``_``."""
    if not name.startswith("/") or name.endswith("/") or "//" in name:
        return name == "/"
    return all(tok and (tok[0].isalpha() or tok[0] == "_")
               and all(c.isalnum() or c == "_" for c in tok) for tok in name[1:].split("/"))


def parse_ros_section(table: object, source: str | Path | None = None) -> RosSettings:
    """Check a ``[ros]`` table (a dict from TOML) and return its :class:`RosSettings`.

    Raises:
        RosSettingsError: an unknown key, a name that is not a global ROS name, a
            non-positive timeout, ... (naming the file, the key and the value).
    """
    where = f"{source}: " if source else ""

    def fail(key: str, value: object, problem: str) -> RosSettingsError:
        return RosSettingsError(f"{where}ros.{key} = {short_repr(value)}: {problem}")

    if table is None:
        return RosSettings()
    if not isinstance(table, dict):
        raise RosSettingsError(f"{where}ros = {short_repr(table)}: must be a table ([ros])")
    known = {f.name for f in fields(RosSettings)}
    values: dict[str, Any] = {}
    for key, value in table.items():
        if key not in known:
            raise fail(key, value, f"unknown key; known keys: {', '.join(sorted(known))}")
        if key in _NAME_KEYS:
            if not isinstance(value, str) or not _valid_name(value):
                raise fail(key, value, "must be a global ROS name such as \"/robot/topic\"")
            values[key] = value
        elif key in _TIME_KEYS:
            if isinstance(value, bool) or not isinstance(value, int | float) \
                    or not math.isfinite(value) or value <= 0:
                raise fail(key, value, "must be a positive number of seconds")
            values[key] = float(value)
        elif key in _BOOL_KEYS:
            if not isinstance(value, bool):
                raise fail(key, value, "must be true or false")
            values[key] = value
        else:
            size = _JOINT_KEYS[key]
            if (not isinstance(value, list) or len(value) != size
                    or not all(isinstance(v, str) and v for v in value)
                    or len(set(value)) != size):
                raise fail(key, value, f"must be a list of {size} different joint names")
            values[key] = tuple(value)
    settings = RosSettings(**values)
    joints = (*settings.arm_joint_names, *settings.wheel_joint_names)
    if len(set(joints)) != len(joints):
        raise fail("wheel_joint_names", list(settings.wheel_joint_names),
                   "must differ from the arm joint names")
    return settings


def load_ros_settings(path: str | Path | None) -> RosSettings:
    """The :class:`RosSettings` of the ``[ros]`` section of scenario file ``path`` (the
    defaults when ``path`` is ``None`` or the file has no ``[ros]`` section)."""
    if path is None:
        return RosSettings()
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise RosSettingsError(f"{path}: cannot read the [ros] section: {exc}") from exc
    return parse_ros_section(data.get("ros"), path)
