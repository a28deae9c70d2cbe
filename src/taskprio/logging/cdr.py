"""A small CDR encoder for the ROS 2 message types of the run log.

ROS 2 messages travel as CDR (XCDR1, little endian): a 4-byte encapsulation header
``00 01 00 00``, then the fields in declaration order, each primitive aligned to its own
size (at most 8) counted from the end of the header; strings are a ``uint32`` length
(including the terminating NUL), the bytes and a NUL; sequences a ``uint32`` count and the
elements; fixed arrays the elements alone. No padding follows the last field.

Two ways in:

* :func:`encode` encodes any type of :data:`~taskprio.logging.msgdefs.DEFINITIONS` from a
  nested dict (field name -> value), driven by the message definitions;
* ``encode_<type>`` functions take plain numbers and strings and are several times faster;
  :class:`~taskprio.logging.RunLogger`'s typed helpers use them.

Both produce exactly the bytes of rosbags' and rosbag2's serializers (tested byte for byte).
"""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from typing import Any

from .msgdefs import DEFINITIONS, _short

__all__ = [
    "encode",
    "encode_bool",
    "encode_compressed_image",
    "encode_float64",
    "encode_float64_multi_array",
    "encode_joint_state",
    "encode_laser_scan",
    "encode_odometry",
    "encode_pose_stamped",
    "encode_string",
    "encode_tf_message",
]

_HEADER = b"\x00\x01\x00\x00"
_ZEROS = bytes(8)
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_F64 = struct.Struct("<d")
_COVARIANCE = bytes(36 * 8)  # 36 zeros, float64


def _align(buf: bytearray, n: int) -> None:
    """Pad ``buf`` so that the next field starts at a multiple of ``n`` after the header."""
    r = (len(buf) - 4) % n
    if r:
        buf += _ZEROS[: n - r]


_STRINGS: dict[str, bytes] = {}  # encoded short strings (frame ids, names, labels)


def _string(buf: bytearray, text: str) -> None:
    encoded = _STRINGS.get(text)
    if encoded is None:
        data = text.encode()
        encoded = _U32.pack(len(data) + 1) + data + b"\x00"
        if len(data) <= 64 and len(_STRINGS) < 4096:
            _STRINGS[text] = encoded
    r = (len(buf) - 4) % 4
    if r:
        buf += _ZEROS[: 4 - r]
    buf += encoded


def _doubles(buf: bytearray, values: Sequence[float]) -> None:
    """A fixed run of float64 (no count)."""
    _align(buf, 8)
    buf += struct.pack(f"<{len(values)}d", *values)


def _double_seq(buf: bytearray, values: Sequence[float]) -> None:
    """A float64 sequence: count, then the values."""
    _align(buf, 4)
    buf += _U32.pack(len(values))
    if values:
        _align(buf, 8)
        buf += struct.pack(f"<{len(values)}d", *values)


def _header(buf: bytearray, sec: int, nanosec: int, frame_id: str) -> None:
    """std_msgs/Header: builtin_interfaces/Time stamp, string frame_id."""
    _align(buf, 4)
    buf += _STAMP.pack(sec, nanosec)
    _string(buf, frame_id)


# --------------------------------------------------------------------------- typed fast paths
def encode_float64(value: float) -> bytes:
    """std_msgs/Float64."""
    return _HEADER + _F64.pack(value)


def encode_bool(value: bool) -> bytes:
    """std_msgs/Bool."""
    return _HEADER + (b"\x01" if value else b"\x00")


def encode_string(text: str) -> bytes:
    """std_msgs/String."""
    buf = bytearray(_HEADER)
    _string(buf, text)
    return bytes(buf)


_FMA: dict[tuple[str, int], tuple[bytes, struct.Struct]] = {}


def _float_array_layout(label: str, n: int) -> tuple[bytes, struct.Struct]:
    """The bytes of a one-dimension Float64MultiArray of ``n`` values before its data
    (encapsulation header included), and the struct of the data."""
    cached = _FMA.get((label, n))
    if cached is None:
        buf = bytearray(_HEADER)
        buf += _U32.pack(1)  # one dim
        _string(buf, label)
        _align(buf, 4)
        buf += struct.pack("<II", n, n)
        buf += _U32.pack(0)  # data_offset
        buf += _U32.pack(n)
        if n:
            _align(buf, 8)
        cached = (bytes(buf), struct.Struct(f"<{n}d"))
        if len(_FMA) < 1024:
            _FMA[(label, n)] = cached
    return cached


def encode_float64_multi_array(label: str, data: Sequence[float]) -> bytes:
    """std_msgs/Float64MultiArray with one layout dimension (size = stride = len(data))."""
    prefix, doubles = _float_array_layout(label, len(data))
    return prefix + doubles.pack(*data)


# Fixed layouts: once the strings of a message are known, everything after the stamp is at
# a fixed offset, so one struct format (the strings as one ``s`` field, the padding as ``x``)
# packs the whole message in one call.
def _strings_block(offset: int, strings: Sequence[str], align_after: int) -> bytes:
    """The CDR bytes of ``strings`` (each 4-aligned) starting at ``offset`` after the
    encapsulation header, padded so that the next field is ``align_after``-aligned."""
    buf = bytearray(_HEADER) + bytes(offset)
    for text in strings:
        _string(buf, text)
    _align(buf, align_after)
    return bytes(buf[4 + offset:])


_POSE: dict[str, tuple[bytes, struct.Struct]] = {}


def _pose_layout(frame_id: str) -> tuple[bytes, struct.Struct]:
    """The frame id block of a PoseStamped and the struct of everything after the
    encapsulation header (stamp, block, 7 doubles)."""
    cached = _POSE.get(frame_id)
    if cached is None:
        block = _strings_block(8, (frame_id,), 8)
        cached = (block, struct.Struct(f"<iI{len(block)}s7d"))
        if len(_POSE) < 256:
            _POSE[frame_id] = cached
    return cached


def encode_pose_stamped(sec: int, nanosec: int, frame_id: str,
                        pose: Sequence[float]) -> bytes:
    """geometry_msgs/PoseStamped; ``pose`` is ``(x, y, z, qx, qy, qz, qw)``."""
    block, packer = _pose_layout(frame_id)
    return _HEADER + packer.pack(sec, nanosec, block, *pose)


_ODOM: dict[tuple[str, str], tuple[bytes, struct.Struct]] = {}


def _odometry_layout(frame_id: str, child_frame_id: str) -> tuple[bytes, struct.Struct]:
    """The frame ids block of an Odometry and the struct of everything after the
    encapsulation header."""
    key = (frame_id, child_frame_id)
    cached = _ODOM.get(key)
    if cached is None:
        block = _strings_block(8, key, 8)
        zeros = len(_COVARIANCE)  # the covariances: struct pad bytes are zeros
        cached = (block, struct.Struct(f"<iI{len(block)}s7d{zeros}x6d{zeros}x"))
        if len(_ODOM) < 256:
            _ODOM[key] = cached
    return cached


def encode_odometry(sec: int, nanosec: int, frame_id: str, child_frame_id: str,
                    pose: Sequence[float], twist: Sequence[float]) -> bytes:
    """nav_msgs/Odometry with zero covariances; ``pose`` is ``(x, y, z, qx, qy, qz, qw)``,
    ``twist`` is ``(vx, vy, vz, wx, wy, wz)``."""
    block, packer = _odometry_layout(frame_id, child_frame_id)
    return _HEADER + packer.pack(sec, nanosec, block, *pose, *twist)


_JS: dict[tuple, tuple[bytes, struct.Struct]] = {}


def encode_joint_state(sec: int, nanosec: int, frame_id: str, names: Sequence[str],
                       position: Sequence[float], velocity: Sequence[float] = (),
                       effort: Sequence[float] = ()) -> bytes:
    """sensor_msgs/JointState."""
    block, packer = _joint_state_layout(frame_id, names, len(position), len(velocity),
                                        len(effort))
    return _HEADER + packer.pack(sec, nanosec, block, len(position), *position, len(velocity),
                                 *velocity, len(effort), *effort)


def _joint_state_layout(frame_id: str, names: Sequence[str], n_position: int,
                        n_velocity: int, n_effort: int) -> tuple[bytes, struct.Struct]:
    """The bytes of a JointState between its stamp and its position count, and the struct
    of everything after the encapsulation header."""
    key = (frame_id, tuple(names), n_position, n_velocity, n_effort)
    cached = _JS.get(key)
    if cached is None:
        # Everything after the stamp is fixed by the key: one struct format packs it all.
        block = _names_block(frame_id, names)
        fmt = f"<iI{len(block)}s"
        offset = 8 + len(block)  # from the end of the encapsulation header
        for count in (n_position, n_velocity, n_effort):
            pad = -offset % 4
            fmt += "x" * pad + "I"
            offset += pad + 4
            if count:
                pad = -offset % 8
                fmt += "x" * pad + f"{count}d"
                offset += pad + 8 * count
        cached = (block, struct.Struct(fmt))
        if len(_JS) < 256:
            _JS[key] = cached
    return cached


def _names_block(frame_id: str, names: Sequence[str]) -> bytes:
    """The bytes of a JointState between its stamp and its position count."""
    buf = bytearray(_HEADER)
    buf += bytes(8)
    _string(buf, frame_id)
    _align(buf, 4)
    buf += _U32.pack(len(names))
    for name in names:
        _string(buf, name)
    return bytes(buf[12:])


_TF: dict[tuple[tuple[str, str], ...], tuple[tuple[bytes, ...], struct.Struct]] = {}


def _tf_layout(frames: tuple[tuple[str, str], ...]) -> tuple[tuple[bytes, ...], struct.Struct]:
    fmt, blocks, offset = "<I", [], 4  # the count, then per transform:
    for parent, child in frames:
        pad = -offset % 4  # header: stamp (4-aligned), frame id; child id; 7 doubles
        fmt += "x" * pad + "iI"
        offset += pad + 8
        block = _strings_block(offset, (parent, child), 8)
        fmt += f"{len(block)}s7d"
        offset += len(block) + 56
        blocks.append(block)
    return tuple(blocks), struct.Struct(fmt)


def encode_tf_message(
    transforms: Sequence[tuple[int, int, str, str, Sequence[float]]],
) -> bytes:
    """tf2_msgs/TFMessage from ``(sec, nanosec, parent, child, (tx, ty, tz, qx, qy, qz, qw))``."""
    key = tuple((parent, child) for _, _, parent, child, _ in transforms)
    cached = _TF.get(key)
    if cached is None:
        cached = _tf_layout(key)
        if len(_TF) < 256:
            _TF[key] = cached
    blocks, packer = cached
    args: list[Any] = [len(transforms)]
    for (sec, nanosec, _, _, values), block in zip(transforms, blocks, strict=True):
        args += (sec, nanosec, block, *values)
    return _HEADER + packer.pack(*args)


def encode_compressed_image(sec: int, nanosec: int, frame_id: str, fmt: str,
                            data: bytes) -> bytes:
    """sensor_msgs/CompressedImage."""
    buf = bytearray(_HEADER)
    _header(buf, sec, nanosec, frame_id)
    _string(buf, fmt)
    _align(buf, 4)
    buf += _U32.pack(len(data))
    buf += data
    return bytes(buf)


def encode_laser_scan(sec: int, nanosec: int, frame_id: str, angles: Sequence[float],
                      ranges: Sequence[float], intensities: Sequence[float] = ()) -> bytes:
    """sensor_msgs/LaserScan; ``angles`` is ``(angle_min, angle_max, angle_increment,
    time_increment, scan_time, range_min, range_max)`` (float32 each)."""
    buf = bytearray(_HEADER)
    _header(buf, sec, nanosec, frame_id)
    _align(buf, 4)
    buf += struct.pack("<7f", *angles)
    buf += _U32.pack(len(ranges))
    buf += struct.pack(f"<{len(ranges)}f", *ranges)
    buf += _U32.pack(len(intensities))
    buf += struct.pack(f"<{len(intensities)}f", *intensities)
    return bytes(buf)


# --------------------------------------------------------------------------- generic encoder
_PRIMITIVES: dict[str, tuple[str, int]] = {
    "bool": ("?", 1), "byte": ("B", 1), "char": ("B", 1), "octet": ("B", 1),
    "int8": ("b", 1), "uint8": ("B", 1), "int16": ("h", 2), "uint16": ("H", 2),
    "int32": ("i", 4), "uint32": ("I", 4), "int64": ("q", 8), "uint64": ("Q", 8),
    "float32": ("f", 4), "float64": ("d", 8),
}

#: Parsed definitions: type -> [(field name, element type, array: None | -1 seq | N fixed)].
_FIELDS: dict[str, list[tuple[str, str, int | None]]] = {}


def _fields(msg_type: str) -> list[tuple[str, str, int | None]]:
    fields = _FIELDS.get(msg_type)
    if fields is None:
        fields = []
        for line in DEFINITIONS[msg_type].splitlines():
            line = line.split("#", 1)[0].strip()
            if not line or "=" in line:  # a constant (``int32 ARROW=0``) is not a field
                continue
            typ, name = line.split()[:2]
            array: int | None = None
            if typ.endswith("]"):
                typ, size = typ[:-1].split("[")
                array = int(size) if size else -1
            fields.append((name, typ, array))
        _FIELDS[msg_type] = fields
    return fields


def _value(buf: bytearray, typ: str, value: Any, where: str) -> None:
    if typ in _PRIMITIVES:
        code, size = _PRIMITIVES[typ]
        _align(buf, size)
        try:
            buf += struct.pack("<" + code, value)
        except struct.error as exc:
            raise ValueError(f"{where}: {value!r} is not a valid {typ} ({exc})") from exc
    elif typ == "string":
        if not isinstance(value, str):
            raise ValueError(f"{where}: expected a string, got {type(value).__name__}")
        _string(buf, value)
    else:
        _message(buf, typ, value, where)


def _message(buf: bytearray, msg_type: str, message: Mapping[str, Any], where: str) -> None:
    if not isinstance(message, Mapping):
        raise ValueError(f"{where}: expected a mapping for {msg_type}, got "
                         f"{type(message).__name__}")
    for name, typ, array in _fields(msg_type):
        if name not in message:
            raise ValueError(f"{where}: {msg_type} needs field {name!r}")
        value = message[name]
        path = f"{where}.{name}"
        if array is None:
            _value(buf, typ, value, path)
            continue
        if array == -1:
            _align(buf, 4)
            buf += _U32.pack(len(value))
        elif len(value) != array:
            raise ValueError(f"{path}: expected {array} elements, got {len(value)}")
        if typ in ("uint8", "byte", "octet", "char") and isinstance(
                value, bytes | bytearray | memoryview):
            buf += value
        elif typ in _PRIMITIVES and len(value):
            code, size = _PRIMITIVES[typ]
            _align(buf, size)
            try:
                buf += struct.pack(f"<{len(value)}{code}", *value)
            except struct.error as exc:
                raise ValueError(f"{path}: not a list of {typ} ({exc})") from exc
        else:
            for i, item in enumerate(value):
                _value(buf, typ, item, f"{path}[{i}]")


def encode(msg_type: str, message: Mapping[str, Any]) -> bytes:
    """CDR bytes of ``message`` (nested dicts) of ``msg_type`` (``pkg/Type`` or
    ``pkg/msg/Type``); :class:`ValueError` names a missing field or a bad value."""
    short = _short(msg_type)
    if short not in DEFINITIONS:
        raise KeyError(f"no message definition for {msg_type!r}")
    buf = bytearray(_HEADER)
    _message(buf, short, message, short)
    return bytes(buf)
