"""Run logs: MCAP files with ROS 2 message types, and their reader.

``RunLogger`` writes, ``read_messages`` / ``read_log`` read (also truncated files),
``repair_log`` rewrites a damaged file as a complete one;
``topics`` holds every topic, frame and joint name.
"""

from . import topics
from .mcap_log import (
    LogContents,
    LoggedMessage,
    RunLogger,
    quaternion_from_matrix,
    quaternion_from_yaw,
    read_log,
    read_messages,
    seconds_to_ns,
)
from .repair import RepairResult, repair_log

__all__ = [
    "LogContents",
    "LoggedMessage",
    "RepairResult",
    "RunLogger",
    "quaternion_from_matrix",
    "quaternion_from_yaw",
    "read_log",
    "read_messages",
    "repair_log",
    "seconds_to_ns",
    "topics",
]
