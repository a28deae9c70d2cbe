"""Topic names, frame ids and joint names of every log record, in one place.

Names follow the University of Girona course stack (``docs/reference.md``) where the
course stack has the signal; the controller's own signals live under ``/taskprio``.
All frames are NED (x north/forward, y east/right, z down).
"""

from __future__ import annotations

import re

__all__ = [
    "ARM_JOINTS",
    "ARUCO_DETECTIONS",
    "ARUCO_POSE",
    "BASE_FRAME",
    "CAMERA_COMPRESSED",
    "CMD_ARM",
    "CMD_ARM_DQ",
    "CMD_WHEELS",
    "CMD_ZETA",
    "DEFAULT_LABELS",
    "DETECTION_MARKERS",
    "EE_ERROR_NORM",
    "EE_FRAME",
    "EE_POSE",
    "EE_TARGET",
    "FRONTIER_MARKERS",
    "JOINT_STATES",
    "LIDAR",
    "MISSION_EVENTS",
    "MISSION_STATUS",
    "OBSTACLE_DISTANCE",
    "ODOM",
    "ODOM_GROUND_TRUTH",
    "PLANNED_PATH",
    "PUMP_STATE",
    "SIM_WARNINGS",
    "SLAM_MAP",
    "SLAM_PATH",
    "SLAM_POSE",
    "TASKS_PREFIX",
    "TF",
    "TF_STATIC",
    "WHEEL_JOINTS",
    "WORLD_FRAME",
    "sanitize_name",
    "task_activation_topic",
    "task_error_topic",
]

# --- course-stack topics -------------------------------------------------------------
#: sensor_msgs/JointState: arm joints ``swiftpro/joint1..4`` (rad, rad/s) and wheels.
JOINT_STATES = "/turtlebot/joint_states"
#: nav_msgs/Odometry: dead-reckoning odometry of the base (m, rad, m/s, rad/s).
ODOM = "/turtlebot/odom"
#: nav_msgs/Odometry: ground-truth base pose (simulator only).
ODOM_GROUND_TRUTH = "/turtlebot/kobuki/odom_ground_truth"
#: std_msgs/Float64MultiArray: wheel angular velocities [left, right], rad/s.
CMD_WHEELS = "/turtlebot/kobuki/commands/wheel_velocities"
#: std_msgs/Float64MultiArray: arm joint rates [dq1..dq4], rad/s.
CMD_ARM = "/turtlebot/swiftpro/joint_velocity_controller/command"
#: std_msgs/Bool: vacuum pump state (True = sucking).
PUMP_STATE = "/turtlebot/swiftpro/vacuum_gripper/pump_state"
#: sensor_msgs/LaserScan of the RPLidar A2.
LIDAR = "/turtlebot/kobuki/sensors/rplidar"
#: sensor_msgs/CompressedImage (jpeg) of the RealSense colour camera.
CAMERA_COMPRESSED = "/turtlebot/kobuki/sensors/realsense/color/image_color/compressed"
#: tf2_msgs/TFMessage, dynamic and static transforms.
TF = "/tf"
TF_STATIC = "/tf_static"

# --- controller topics ---------------------------------------------------------------
#: std_msgs/Float64MultiArray: commanded quasi-velocities [v, w, dq1..dq4] (m/s, rad/s).
CMD_ZETA = "/taskprio/cmd/zeta"
#: std_msgs/Float64MultiArray: commanded arm joint rates of an arm-only run, rad/s.
CMD_ARM_DQ = "/taskprio/cmd/arm_dq"
#: geometry_msgs/PoseStamped: end-effector pose in the world frame (m, yaw about z).
EE_POSE = "/taskprio/ee_pose"
#: geometry_msgs/PoseStamped: end-effector target in the world frame.
EE_TARGET = "/taskprio/ee_target"
#: std_msgs/Float64: norm of the end-effector task error (m, or mixed m/rad).
EE_ERROR_NORM = "/taskprio/ee_error_norm"
#: std_msgs/Float64: distance from the guarded point to the nearest obstacle, m.
OBSTACLE_DISTANCE = "/taskprio/obstacle_distance"
#: std_msgs/String: mission / behaviour-tree status text.
MISSION_STATUS = "/taskprio/mission/status"
#: geometry_msgs/PoseStamped: world pose of each detected ArUco marker (yaw: face normal).
ARUCO_POSE = "/taskprio/aruco/marker_pose"
#: std_msgs/String: every ArUco detection (id, world position, range).
ARUCO_DETECTIONS = "/taskprio/aruco/detections"
#: std_msgs/String: mission events (sub-task starts and ends, detections, failure reasons).
MISSION_EVENTS = "/taskprio/mission/events"
#: Warnings of the simulator (MuJoCo's instability warnings, ...), std_msgs/String.
SIM_WARNINGS = "/taskprio/sim/warnings"
#: Prefix of the per-task topics ``<prefix>/<name>/error`` and ``<prefix>/<name>/activation``.
TASKS_PREFIX = "/taskprio/tasks"

# --- frames and joints ---------------------------------------------------------------
#: nav_msgs/OccupancyGrid: the SLAM map (mission I).
SLAM_MAP = "/taskprio/slam/map"
#: geometry_msgs/PoseStamped: the SLAM pose (mission I).
SLAM_POSE = "/taskprio/slam/pose"
#: nav_msgs/Path: the SLAM trajectory so far (mission I).
SLAM_PATH = "/taskprio/slam/path"
#: nav_msgs/Path: the latest global plan (mission I).
PLANNED_PATH = "/taskprio/nav/plan"
#: visualization_msgs/MarkerArray: frontier cells, clusters and the exploration goal (mission I).
FRONTIER_MARKERS = "/taskprio/nav/frontiers"
#: visualization_msgs/MarkerArray: detected objects (wanted, placed, ignored) and place
#: locations (mission I).
DETECTION_MARKERS = "/taskprio/aruco/markers"
WORLD_FRAME = "world_ned"
BASE_FRAME = "turtlebot/kobuki/base_footprint"
EE_FRAME = "turtlebot/swiftpro/end_effector"
ARM_JOINTS: tuple[str, ...] = tuple(f"swiftpro/joint{i}" for i in range(1, 5))
WHEEL_JOINTS: tuple[str, ...] = (
    "turtlebot/kobuki/wheel_left_joint",
    "turtlebot/kobuki/wheel_right_joint",
)

#: Default ``layout.dim[0].label`` of the Float64MultiArray command topics.
DEFAULT_LABELS: dict[str, str] = {
    CMD_ZETA: "v,w,dq1,dq2,dq3,dq4",
    CMD_ARM_DQ: "dq1,dq2,dq3,dq4",
    CMD_ARM: "dq1,dq2,dq3,dq4",
    CMD_WHEELS: "left,right",
}

_BAD = re.compile(r"[^A-Za-z0-9_]+")


def sanitize_name(name: str) -> str:
    """Turn a free task name into one valid ROS name token.

    Lower-cases, replaces every run of characters other than letters, digits and ``_`` by
    ``_``, strips leading/trailing ``_`` and prefixes ``t_`` if the result is empty or
    starts with a digit (ROS name tokens may not).
    """
    token = _BAD.sub("_", name.strip().lower()).strip("_")
    token = re.sub(r"_+", "_", token)
    if not token or token[0].isdigit():
        token = f"t_{token}" if token else "t_unnamed"
    return token


def task_error_topic(name: str) -> str:
    """Topic of a task's error vector (std_msgs/Float64MultiArray)."""
    return f"{TASKS_PREFIX}/{sanitize_name(name)}/error"


def task_activation_topic(name: str) -> str:
    """Topic of a task's activation, 0 or 1 (std_msgs/Float64)."""
    return f"{TASKS_PREFIX}/{sanitize_name(name)}/activation"
