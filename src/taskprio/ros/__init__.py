"""ROS 1 adapter: the robot interface on the course's topics, a ROS node serving taskprio's
simulators, and missions over ROS.

``rospy`` is imported only inside this package, and only when :class:`RosRobot`,
:class:`SimNode` or the mission runner are first used: ``taskprio.ros.settings`` (the
``[ros]`` scenario section) and ``taskprio.ros.watchdog`` work without ROS.
"""

from __future__ import annotations

from typing import Any

from .settings import RosSettings, RosSettingsError, load_ros_settings, parse_ros_section
from .watchdog import Watchdog, WatchdogEvent

__all__ = [
    "RosRobot",
    "RosSettings",
    "RosSettingsError",
    "RosTopicError",
    "SimNode",
    "Watchdog",
    "WatchdogEvent",
    "load_ros_settings",
    "parse_ros_section",
    "run_ros_mission",
]


def __getattr__(name: str) -> Any:
    if name in ("RosRobot", "RosTopicError"):
        from . import robot

        return getattr(robot, name)
    if name == "SimNode":
        from .sim_node import SimNode

        return SimNode
    if name == "run_ros_mission":
        from .mission import run_ros_mission

        return run_ros_mission
    raise AttributeError(f"module 'taskprio.ros' has no attribute {name!r}")
