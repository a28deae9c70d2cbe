"""Message conversions (needs the ROS message packages, not a master)."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("rospy", reason="ROS 1 (rospy) is not installed; `make setup` does it "
                                    "as root with apt-get")

from taskprio.interface import LaserScan
from taskprio.ros import messages


@pytest.mark.parametrize("z_up", [True, False])
def test_scan_round_trip(z_up: bool) -> None:
    n = 8
    ranges = np.array([1.0, 2.0, np.inf, 3.0, 0.5, 4.0, 5.0, 6.0])
    scan = LaserScan(-math.pi, 2 * math.pi / n, ranges, 0.15, 12.0, 1.5)
    msg = messages.scan_to_msg(scan, None, "lidar", z_up=z_up)
    back = messages.scan_from_msg(msg, 1.5, z_up=z_up)
    np.testing.assert_allclose(back.angles, scan.angles, atol=1e-12)
    np.testing.assert_array_equal(back.ranges, ranges)


def test_scan_to_ros_is_counter_clockwise() -> None:
    """taskprio's angles are clockwise (about z down): a ray to the robot's right
    (+pi/2) is at -pi/2 in ROS's z-up convention."""
    scan = LaserScan(-math.pi / 2, math.pi / 2, np.array([1.0, 2.0, 3.0]), 0.1, 10.0, 0.0)
    msg = messages.scan_to_msg(scan, None, "lidar")
    ros_angles = msg.angle_min + msg.angle_increment * np.arange(3)
    ros = dict(zip(np.round(ros_angles, 6), msg.ranges, strict=True))
    assert ros[round(-math.pi / 2, 6)] == 3.0  # right of the robot
    assert ros[round(math.pi / 2, 6)] == 1.0  # left


def test_out_of_range_readings_are_inf() -> None:
    scan = LaserScan(0.0, 0.1, np.array([0.05, 1.0, 20.0]), 0.15, 12.0, 0.0)
    msg = messages.scan_to_msg(scan, None, "lidar", z_up=False)
    msg.ranges[1] = float("nan")
    back = messages.scan_from_msg(msg, 0.0, z_up=False)
    assert np.all(np.isinf(back.ranges))


def test_image_round_trip_and_bgr() -> None:
    rgb = np.random.default_rng(0).integers(0, 255, (4, 6, 3), dtype=np.uint8)
    msg = messages.rgb_to_image(rgb, None, "cam")
    np.testing.assert_array_equal(messages.image_to_rgb(msg), rgb)
    msg.encoding = "bgr8"
    np.testing.assert_array_equal(messages.image_to_rgb(msg), rgb[:, :, ::-1])
    msg.encoding = "16UC1"
    with pytest.raises(ValueError, match="'16UC1' is not supported"):
        messages.image_to_rgb(msg)


def test_float_array_is_plain_and_labelled() -> None:
    msg = messages.float_array(np.array([1.0, -2.5]), "left,right")
    assert msg.data == [1.0, -2.5] and type(msg.data[0]) is float
    assert msg.layout.dim[0].label == "left,right" and msg.layout.dim[0].size == 2
    buf = __import__("io").BytesIO()
    msg.serialize(buf)  # numpy >= 2.3 safe: no numpy_msg
    assert len(buf.getvalue()) > 16


def test_yaw_round_trip() -> None:
    for yaw in (-3.0, -0.5, 0.0, 1.2, 3.1):
        assert messages.yaw_from_quaternion(messages.quaternion_from_yaw(yaw)) == \
            pytest.approx(yaw)


def test_depth_round_trip_and_the_realsense_millimetres() -> None:
    depth = np.array([[0.5, 1.25, np.nan], [2.0, 0.0, 3.5]], dtype=np.float32)
    msg = messages.depth_to_image(depth, None, "cam")
    assert msg.encoding == "32FC1" and msg.step == 12
    back = messages.image_to_depth(msg)
    assert back.dtype == np.float32 and back.shape == (2, 3)
    np.testing.assert_array_equal(back, [[0.5, 1.25, np.nan], [2.0, np.nan, 3.5]])
    # The RealSense driver's aligned depth: 16UC1 millimetres, 0 = no data, rows padded.
    mm = np.array([[500, 0, 1250], [2000, 65535, 7]], dtype="<u2")
    padded = np.zeros((2, 4), dtype="<u2")
    padded[:, :3] = mm
    msg.encoding, msg.width, msg.step, msg.data = "16UC1", 3, 8, padded.tobytes()
    np.testing.assert_allclose(messages.image_to_depth(msg),
                               [[0.5, np.nan, 1.25], [2.0, 65.535, 0.007]], rtol=1e-6)
    msg.is_bigendian, msg.data = 1, padded.astype(">u2").tobytes()
    np.testing.assert_allclose(messages.image_to_depth(msg)[0], [0.5, np.nan, 1.25])
    msg.data = msg.data[:10]
    with pytest.raises(ValueError, match="too short for 2 x 3 16UC1"):
        messages.image_to_depth(msg)
    msg.encoding = "rgb8"
    with pytest.raises(ValueError, match="'rgb8' is not supported"):
        messages.image_to_depth(msg)
    with pytest.raises(ValueError, match="h x w"):
        messages.depth_to_image(np.zeros((2, 2, 1)), None, "cam")
