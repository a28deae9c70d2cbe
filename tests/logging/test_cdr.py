"""The CDR encoder against rosbags' serializer (what rosbag2 writes), byte for byte."""

from __future__ import annotations

import random

import numpy as np
import pytest

from taskprio.logging import cdr
from taskprio.logging.msgdefs import DEFINITIONS, schema_name

typesys = pytest.importorskip("rosbags.typesys")
STORE = typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)
T = STORE.types

# Strings of every length modulo 8 exercise every alignment after them.
NAMES = ["", "a", "ab", "abc", "abcd", "world_ned", "turtlebot/kobuki/base_footprint", "é°"]


def ser(msg: object, typ: str) -> bytes:
    return bytes(STORE.serialize_cdr(msg, typ))


def header(sec: int, nsec: int, frame: str) -> object:
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
                                    frame_id=frame)


def pose(v: list[float]) -> object:
    return T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=v[0], y=v[1], z=v[2]),
        orientation=T["geometry_msgs/msg/Quaternion"](x=v[3], y=v[4], z=v[5], w=v[6]))


def vec3(v: list[float]) -> object:
    return T["geometry_msgs/msg/Vector3"](x=v[0], y=v[1], z=v[2])


def values(rng: random.Random, n: int) -> list[float]:
    return [rng.uniform(-1e3, 1e3) for _ in range(n)]


@pytest.mark.parametrize("frame", NAMES)
def test_typed_encoders_match_rosbags(frame: str) -> None:
    rng = random.Random(len(frame))
    sec, nsec = rng.randrange(2**31), rng.randrange(10**9)
    names = NAMES[: rng.randrange(1, len(NAMES))]
    pos, vel = values(rng, len(names)), values(rng, len(names))
    js = T["sensor_msgs/msg/JointState"](header=header(sec, nsec, frame), name=names,
                                          position=np.array(pos), velocity=np.array(vel),
                                          effort=np.array([], float))
    assert cdr.encode_joint_state(sec, nsec, frame, names, pos, vel) == ser(
        js, "sensor_msgs/msg/JointState")

    p, tw = values(rng, 7), values(rng, 6)
    od = T["nav_msgs/msg/Odometry"](
        header=header(sec, nsec, frame), child_frame_id=frame + "x",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose(p), covariance=np.zeros(36)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=vec3(tw[:3]), angular=vec3(tw[3:])),
            covariance=np.zeros(36)))
    assert cdr.encode_odometry(sec, nsec, frame, frame + "x", p, tw) == ser(
        od, "nav_msgs/msg/Odometry")

    ps = T["geometry_msgs/msg/PoseStamped"](header=header(sec, nsec, frame), pose=pose(p))
    assert cdr.encode_pose_stamped(sec, nsec, frame, p) == ser(
        ps, "geometry_msgs/msg/PoseStamped")

    tfs = [(sec, nsec, NAMES[i], NAMES[-1 - i], values(rng, 7)) for i in range(3)]
    tf = T["tf2_msgs/msg/TFMessage"](transforms=[
        T["geometry_msgs/msg/TransformStamped"](
            header=header(s, n, a), child_frame_id=b,
            transform=T["geometry_msgs/msg/Transform"](
                translation=vec3(v[:3]),
                rotation=T["geometry_msgs/msg/Quaternion"](x=v[3], y=v[4], z=v[5], w=v[6])))
        for s, n, a, b, v in tfs])
    assert cdr.encode_tf_message(tfs) == ser(tf, "tf2_msgs/msg/TFMessage")

    for data in ([], values(rng, 1), values(rng, 6)):
        fa = T["std_msgs/msg/Float64MultiArray"](
            layout=T["std_msgs/msg/MultiArrayLayout"](
                dim=[T["std_msgs/msg/MultiArrayDimension"](label=frame, size=len(data),
                                                           stride=len(data))],
                data_offset=0),
            data=np.array(data, float))
        assert cdr.encode_float64_multi_array(frame, data) == ser(
            fa, "std_msgs/msg/Float64MultiArray")

    jpeg = bytes(rng.randrange(256) for _ in range(len(frame) * 3 + 1))
    im = T["sensor_msgs/msg/CompressedImage"](header=header(sec, nsec, frame), format="jpeg",
                                               data=np.frombuffer(jpeg, np.uint8))
    assert cdr.encode_compressed_image(sec, nsec, frame, "jpeg", jpeg) == ser(
        im, "sensor_msgs/msg/CompressedImage")

    angles = [float(np.float32(v)) for v in values(rng, 7)]
    ranges = [float(np.float32(v)) for v in values(rng, 5)] + [float("inf")]
    scan = T["sensor_msgs/msg/LaserScan"](
        header=header(sec, nsec, frame), angle_min=angles[0], angle_max=angles[1],
        angle_increment=angles[2], time_increment=angles[3], scan_time=angles[4],
        range_min=angles[5], range_max=angles[6], ranges=np.array(ranges, np.float32),
        intensities=np.array([], np.float32))
    assert cdr.encode_laser_scan(sec, nsec, frame, angles, ranges) == ser(
        scan, "sensor_msgs/msg/LaserScan")

    assert cdr.encode_string(frame) == ser(T["std_msgs/msg/String"](data=frame),
                                           "std_msgs/msg/String")
    x = rng.uniform(-1, 1)
    assert cdr.encode_float64(x) == ser(T["std_msgs/msg/Float64"](data=x), "std_msgs/msg/Float64")
    for flag in (True, False):
        assert cdr.encode_bool(flag) == ser(T["std_msgs/msg/Bool"](data=flag),
                                            "std_msgs/msg/Bool")


def _random_dict(typ: str, rng: random.Random) -> tuple[dict, object]:
    """A random message of ``typ`` as a dict (for cdr.encode) and a rosbags object."""
    fields, kwargs = {}, {}
    for name, elem, array in cdr._fields(typ):
        def one(elem: str = elem) -> tuple[object, object]:
            if elem == "string":
                s = rng.choice(NAMES)
                return s, s
            if elem in ("float64", "float32"):
                v = rng.uniform(-5, 5)
                v = float(np.float32(v)) if elem == "float32" else v
                return v, v
            if elem in ("uint32", "int32", "uint8"):
                v = rng.randrange(200)
                return v, v
            if elem == "int8":
                v = rng.randrange(-1, 101)
                return v, v
            if elem == "bool":
                v = rng.random() < 0.5
                return v, v
            return _random_dict(elem, rng)

        if array is None:
            fields[name], kwargs[name] = one()
            continue
        n = array if array > 0 else rng.randrange(4)
        items = [one() for _ in range(n)]
        fields[name] = [a for a, _ in items]
        if elem in ("float64", "float32", "uint8", "uint32", "int8"):
            dtype = {"float64": float, "float32": np.float32, "uint8": np.uint8,
                     "uint32": np.uint32, "int8": np.int8}[elem]
            kwargs[name] = np.array([b for _, b in items], dtype)
        else:
            kwargs[name] = [b for _, b in items]
    return fields, T[schema_name(typ)](**kwargs)


@pytest.mark.parametrize("typ", sorted(DEFINITIONS))
def test_generic_encoder_matches_rosbags_for_every_type(typ: str) -> None:
    rng = random.Random(typ)
    for _ in range(20):
        message, theirs = _random_dict(typ, rng)
        assert cdr.encode(typ, message) == ser(theirs, schema_name(typ)), message


def test_generic_encoder_names_bad_input() -> None:
    with pytest.raises(ValueError, match="needs field 'data'"):
        cdr.encode("std_msgs/Float64", {})
    with pytest.raises(ValueError, match=r"covariance: expected 36 elements"):
        cdr.encode("geometry_msgs/PoseWithCovariance",
                   {"pose": {"position": {"x": 0, "y": 0, "z": 0},
                             "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}},
                    "covariance": [0.0]})
    with pytest.raises(KeyError, match="no message definition"):
        cdr.encode("std_msgs/Nope", {})
