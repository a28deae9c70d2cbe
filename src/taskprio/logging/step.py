"""Messages of fixed layout, so that a whole logged step is packed in one ``struct`` call.

A mission logs its state (15-25 messages of one time stamp) at 20 Hz. Encoded one message
at a time (:mod:`.cdr`'s ``encode_<type>`` functions through
:class:`~taskprio.logging.RunLogger`'s typed helpers), each message costs a few microseconds
of Python calls, most of them spent on things that do not change from step to step: the
frame ids, names and labels, the field offsets, the MCAP record header's length and channel.

Here a :class:`FixedMessage` describes one message of a fixed layout (its topic, its CDR
``struct`` format with the constant strings as ``s`` fields, its size), and
:meth:`RunLogger.write_step <taskprio.logging.RunLogger.write_step>` packs the MCAP records of
every message of a step, headers and CDR payloads, with one ``struct.Struct`` compiled once
per combination of messages. The bytes are exactly those of the typed helpers (tested byte
for byte against them).

The ``*_message`` constructors are cached: the same arguments give the same object, so a
step's tuple of messages is a cheap dictionary key.
"""

from __future__ import annotations

import functools
import math
import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from . import cdr, topics
from .mcap_log import _quaternion

__all__ = [
    "FixedMessage",
    "bool_message",
    "float64_message",
    "float_array_message",
    "joint_state_message",
    "odometry_message",
    "pose_message",
    "pose_values",
    "tf_message",
    "transform_values",
]

#: ``args(sec, nanosec, values)``: the struct arguments of one message's CDR payload.
ArgsFn = Callable[[int, int, Any], Sequence[Any]]


@dataclass(frozen=True, eq=False)
class FixedMessage:
    """One message of fixed layout on ``topic``.

    Attributes:
        topic: the topic.
        msg_type: ``pkg/Type``.
        fmt: ``struct`` format of the CDR payload (encapsulation header included), without
            the byte-order character.
        size: payload size, bytes.
        args: ``args(sec, nanosec, values)`` -> the arguments of ``fmt``; what ``values`` is
            depends on the type (see the constructors).
    """

    topic: str
    msg_type: str
    fmt: str
    size: int
    args: ArgsFn

    def encode(self, sec: int, nanosec: int, values: Any) -> bytes:
        """The CDR bytes of one message (what :meth:`RunLogger.write_step` packs)."""
        return struct.pack("<" + self.fmt, *self.args(sec, nanosec, values))


def _fixed(topic: str, msg_type: str, fmt: str, args: ArgsFn) -> FixedMessage:
    return FixedMessage(topic, msg_type, fmt, struct.calcsize("<" + fmt), args)


_HEADER = cdr._HEADER


@functools.lru_cache(maxsize=256)
def joint_state_message(topic: str, frame_id: str, names: tuple[str, ...]) -> FixedMessage:
    """sensor_msgs/JointState with positions and velocities of every joint in ``names``;
    ``values`` is ``(positions, velocities)`` (float sequences, rad and rad/s)."""
    n = len(names)
    block, packer = cdr._joint_state_layout(frame_id, names, n, n, 0)

    def args(sec: int, nanosec: int, values: Any) -> Sequence[Any]:
        pos, vel = values
        return (_HEADER, sec, nanosec, block, n, *pos, n, *vel, 0)

    return _fixed(topic, "sensor_msgs/JointState", "4s" + packer.format[1:], args)


@functools.lru_cache(maxsize=256)
def odometry_message(topic: str, frame_id: str = topics.WORLD_FRAME,
                     child_frame_id: str = topics.BASE_FRAME) -> FixedMessage:
    """nav_msgs/Odometry with zero covariances; ``values`` is ``(pose, twist)``:
    ``(x, y, z, qx, qy, qz, qw)`` and ``(vx, vy, vz, wx, wy, wz)``."""
    block, packer = cdr._odometry_layout(frame_id, child_frame_id)

    def args(sec: int, nanosec: int, values: Any) -> Sequence[Any]:
        pose, twist = values
        return (_HEADER, sec, nanosec, block, *pose, *twist)

    return _fixed(topic, "nav_msgs/Odometry", "4s" + packer.format[1:], args)


@functools.lru_cache(maxsize=256)
def tf_message(topic: str, frames: tuple[tuple[str, str], ...]) -> FixedMessage:
    """tf2_msgs/TFMessage of ``frames`` ``(parent, child)``, all stamped with the step's
    time; ``values`` is one ``(tx, ty, tz, qx, qy, qz, qw)`` per frame."""
    blocks, packer = cdr._tf_layout(frames)
    n = len(frames)

    def args(sec: int, nanosec: int, values: Any) -> Sequence[Any]:
        out: list[Any] = [_HEADER, n]
        for block, transform in zip(blocks, values, strict=True):
            out += (sec, nanosec, block, *transform)
        return out

    return _fixed(topic, "tf2_msgs/TFMessage", "4s" + packer.format[1:], args)


@functools.lru_cache(maxsize=1024)
def float_array_message(topic: str, size: int, label: str | None = None) -> FixedMessage:
    """std_msgs/Float64MultiArray of ``size`` values, labelled as
    :meth:`RunLogger.float_array` labels it; ``values`` is the float sequence."""
    lab = label if label is not None else topics.DEFAULT_LABELS.get(topic, "data")
    prefix, packer = cdr._float_array_layout(lab, size)

    def args(sec: int, nanosec: int, values: Any) -> Sequence[Any]:
        return (prefix, *values)

    return _fixed(topic, "std_msgs/Float64MultiArray", f"{len(prefix)}s{packer.format[1:]}",
                  args)


def _float64_args(sec: int, nanosec: int, value: Any) -> Sequence[Any]:
    return (_HEADER, value)


def _bool_args(sec: int, nanosec: int, value: Any) -> Sequence[Any]:
    return (_HEADER, bool(value))


@functools.lru_cache(maxsize=1024)
def float64_message(topic: str) -> FixedMessage:
    """std_msgs/Float64; ``values`` is the float."""
    return _fixed(topic, "std_msgs/Float64", "4sd", _float64_args)


@functools.lru_cache(maxsize=256)
def bool_message(topic: str) -> FixedMessage:
    """std_msgs/Bool; ``values`` is the flag."""
    return _fixed(topic, "std_msgs/Bool", "4s?", _bool_args)


@functools.lru_cache(maxsize=256)
def pose_message(topic: str, frame_id: str = topics.WORLD_FRAME) -> FixedMessage:
    """geometry_msgs/PoseStamped; ``values`` is ``(x, y, z, qx, qy, qz, qw)``."""
    block, packer = cdr._pose_layout(frame_id)

    def args(sec: int, nanosec: int, values: Any) -> Sequence[Any]:
        return (_HEADER, sec, nanosec, block, *values)

    return _fixed(topic, "geometry_msgs/PoseStamped", "4s" + packer.format[1:], args)


def pose_values(x: float, y: float, z: float, yaw: float) -> tuple[float, ...]:
    """``(x, y, z, qx, qy, qz, qw)`` of a position (m) and a yaw about z (rad): the values
    of :meth:`RunLogger.pose <taskprio.logging.RunLogger.pose>` and of the odometry pose."""
    return (x, y, z, 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def transform_values(rows: list[list[float]]) -> tuple[float, ...]:
    """``(tx, ty, tz, qx, qy, qz, qw)`` of a homogeneous transform given as its rows (at
    least the first three, as ``M.tolist()`` gives them): the values of
    :meth:`RunLogger.transforms <taskprio.logging.RunLogger.transforms>`."""
    return (rows[0][3], rows[1][3], rows[2][3], *_quaternion(rows))
