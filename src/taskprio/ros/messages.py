"""Conversions between ROS 1 messages and taskprio's types (plain messages only: rospy's
``numpy_msg`` breaks on numpy >= 2.3).

Conventions: taskprio's world and base frames are NED (z down), see
:mod:`taskprio.robots.params`; a :class:`~taskprio.interface.LaserScan` measures angles
about the base z axis (down), i.e. clockwise seen from above, while a ROS
``sensor_msgs/LaserScan`` in a z-up frame (REP 103) measures them counter-clockwise.
"""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Pose, Quaternion, TransformStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CameraInfo as CameraInfoMsg
from sensor_msgs.msg import Image
from sensor_msgs.msg import LaserScan as LaserScanMsg
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from taskprio.interface import LaserScan

__all__ = [
    "camera_info_msg",
    "float_array",
    "image_to_rgb",
    "odometry_pose",
    "quaternion_from_yaw",
    "rgb_to_image",
    "scan_from_msg",
    "scan_to_msg",
    "transform",
    "yaw_from_quaternion",
]


def float_array(values: object, label: str = "") -> Float64MultiArray:
    """A ``std_msgs/Float64MultiArray`` of ``values`` (one dimension, labelled)."""
    data = [float(v) for v in np.asarray(values, dtype=float).reshape(-1)]
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=len(data), stride=len(data))]
    msg.data = data
    return msg


def quaternion_from_yaw(yaw: float) -> Quaternion:
    """Rotation by ``yaw`` about the frame's z axis."""
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def yaw_from_quaternion(q: Quaternion) -> float:
    """Rotation about z of a quaternion (its heading), rad."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def odometry_pose(msg: Odometry) -> np.ndarray:
    """``[x, y, theta]`` of an odometry message (its frame's axes; NED for the course)."""
    p: Pose = msg.pose.pose
    return np.array([p.position.x, p.position.y, yaw_from_quaternion(p.orientation)])


def scan_to_msg(scan: LaserScan, stamp: object, frame_id: str, z_up: bool = True,
                scan_time: float = 0.1) -> LaserScanMsg:
    """A ROS scan of a taskprio scan (angles flipped for a z-up frame)."""
    msg = LaserScanMsg()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    n = len(scan.ranges)
    ranges = np.asarray(scan.ranges, dtype=float)
    if z_up:
        msg.angle_min = -(scan.angle_min + scan.angle_increment * (n - 1))
        ranges = ranges[::-1]
    else:
        msg.angle_min = scan.angle_min
    msg.angle_increment = scan.angle_increment
    msg.angle_max = msg.angle_min + scan.angle_increment * (n - 1)
    msg.scan_time = scan_time
    msg.range_min, msg.range_max = scan.range_min, scan.range_max
    msg.ranges = [float(r) for r in ranges]
    return msg


def scan_from_msg(msg: LaserScanMsg, time: float, z_up: bool = True) -> LaserScan:
    """A taskprio scan of a ROS scan; readings outside the range limits (or NaN) become
    ``inf`` (nothing hit)."""
    ranges = np.asarray(msg.ranges, dtype=float)
    bad = ~np.isfinite(ranges) | (ranges < msg.range_min) | (ranges > msg.range_max)
    ranges = np.where(bad, np.inf, ranges)
    n = len(ranges)
    if z_up:
        angle_min = -(msg.angle_min + msg.angle_increment * (n - 1))
        ranges = ranges[::-1].copy()
    else:
        angle_min = msg.angle_min
    return LaserScan(angle_min=float(angle_min), angle_increment=float(msg.angle_increment),
                     ranges=ranges, range_min=float(msg.range_min),
                     range_max=float(msg.range_max), time=float(time))


def _image(pixels: np.ndarray, encoding: str, stamp: object, frame_id: str) -> Image:
    """A little-endian ``sensor_msgs/Image`` of a contiguous ``h x w [x c]`` array."""
    msg = Image()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.height, msg.width = int(pixels.shape[0]), int(pixels.shape[1])
    msg.encoding = encoding
    msg.is_bigendian = 0
    msg.step = pixels.strides[0]
    msg.data = pixels.tobytes()
    return msg


def rgb_to_image(rgb: np.ndarray, stamp: object, frame_id: str) -> Image:
    """A ``sensor_msgs/Image`` (rgb8) of an ``h x w x 3`` uint8 image."""
    return _image(np.ascontiguousarray(rgb, dtype=np.uint8), "rgb8", stamp, frame_id)


def image_to_rgb(msg: Image) -> np.ndarray:
    """An ``h x w x 3`` uint8 RGB array of an rgb8, bgr8, rgba8, bgra8 or mono8 image.

    Raises:
        ValueError: another encoding (named in the message).
    """
    channels = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "mono8": 1}
    if msg.encoding not in channels:
        raise ValueError(f"camera image encoding {msg.encoding!r} is not supported; "
                         f"use one of {sorted(channels)}")
    c = channels[msg.encoding]
    buf = np.frombuffer(msg.data, dtype=np.uint8)
    img = buf.reshape(msg.height, msg.step)[:, : msg.width * c].reshape(msg.height, msg.width, c)
    if msg.encoding.startswith("bgr"):
        img = img[:, :, 2::-1]
    elif c == 1:
        img = np.repeat(img, 3, axis=2)
    return np.ascontiguousarray(img[:, :, :3])


def depth_to_image(depth: np.ndarray, stamp: object, frame_id: str) -> Image:
    """A ``sensor_msgs/Image`` (32FC1, metres; NaN where nothing is seen) of an ``h x w``
    depth image in metres along the optical axis (REP 118)."""
    d = np.ascontiguousarray(depth, dtype="<f4")
    if d.ndim != 2:
        raise ValueError(f"depth image must be h x w, got shape {d.shape}")
    return _image(d, "32FC1", stamp, frame_id)


def image_to_depth(msg: Image) -> np.ndarray:
    """An ``h x w`` float32 depth image in metres of a 16UC1 (millimetres, the RealSense
    driver's) or 32FC1 (metres) ``sensor_msgs/Image``; ``NaN`` where the camera saw nothing
    (0, or a non-finite value; REP 118).

    Raises:
        ValueError: another encoding, or data too short for its size (named in the message).
    """
    kinds = {"16UC1": ("u2", 0.001), "mono16": ("u2", 0.001), "32FC1": ("f4", 1.0)}
    if msg.encoding not in kinds:
        raise ValueError(f"depth image encoding {msg.encoding!r} is not supported; "
                         f"use one of {sorted(kinds)}")
    kind, scale = kinds[msg.encoding]
    dtype = np.dtype(kind).newbyteorder(">" if msg.is_bigendian else "<")
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    if step < w * dtype.itemsize or len(msg.data) < h * step:
        raise ValueError(f"depth image data of {len(msg.data)} bytes is too short for "
                         f"{h} x {w} {msg.encoding} with a row step of {step}")
    rows = np.frombuffer(msg.data, dtype=np.uint8, count=h * step).reshape(h, step)
    depth = rows[:, : w * dtype.itemsize].copy().view(dtype).reshape(h, w)
    out = depth.astype(np.float32) * np.float32(scale)
    out[~np.isfinite(out) | (out <= 0.0)] = np.nan
    return out


def camera_info_msg(width: int, height: int, K: np.ndarray, dist: np.ndarray, stamp: object,
                    frame_id: str) -> CameraInfoMsg:
    """A ``sensor_msgs/CameraInfo`` of a pinhole camera (plumb_bob distortion)."""
    msg = CameraInfoMsg()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.width, msg.height = int(width), int(height)
    msg.distortion_model = "plumb_bob"
    msg.D = [float(v) for v in np.asarray(dist, dtype=float).reshape(-1)]
    K = np.asarray(K, dtype=float)
    msg.K = [float(v) for v in K.reshape(-1)]
    msg.R = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    P = np.zeros((3, 4))
    P[:, :3] = K
    msg.P = [float(v) for v in P.reshape(-1)]
    return msg


def transform(parent: str, child: str, position: np.ndarray, yaw: float,
              stamp: object) -> TransformStamped:
    """A ``geometry_msgs/TransformStamped`` of a translation and a yaw."""
    t = TransformStamped()
    t.header.stamp = stamp
    t.header.frame_id = parent
    t.child_frame_id = child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = (
        float(v) for v in position)
    t.transform.rotation = quaternion_from_yaw(yaw)
    return t
