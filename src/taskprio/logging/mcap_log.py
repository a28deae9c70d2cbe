"""MCAP run log with ROS 2 message types (readable in Foxglove, PlotJuggler and ``ros2 bag``).

Every record is CDR-encoded with a ``ros2msg`` schema (see :mod:`.msgdefs`) and the file
carries the ``ros2`` profile. Timestamps are the robot's (simulated) time ``t`` in seconds;
they become ``header.stamp`` and the MCAP ``log_time``/``publish_time`` in nanoseconds.

Robustness: the file is a complete, indexed MCAP after every chunk, and a chunk is written
at least every ``flush_interval`` seconds of wall-clock time (default 1 s), so a process
killed without :meth:`RunLogger.close` (SIGKILL) leaves a file that every MCAP reader opens,
holding everything up to about the last second (see :mod:`.mcap_writer`). A logger that is
garbage-collected or left open at interpreter exit is closed by an ``atexit`` hook.
:func:`read_log` also reads damaged files (a partial copy, a crash in the middle of a
write) by scanning records sequentially and stopping at the first incomplete one, and
:func:`repair_log` (``taskprio repair``) rewrites such a file as a complete MCAP.

Messages are CDR-encoded by :mod:`.cdr` (byte for byte what rosbag2 writes) and written by
:mod:`.mcap_writer`: about 2 us per message, so the state can be logged at the full
control rate.
"""

from __future__ import annotations

import atexit
import contextlib
import functools
import json
import math
import struct
import threading
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap_ros2.decoder import DecoderFactory

from . import cdr, topics
from .mcap_writer import McapFileWriter, PackedLayout, packed_layout
from .msgdefs import full_definition, schema_name

if TYPE_CHECKING:
    from .step import FixedMessage

__all__ = [
    "LogContents",
    "LoggedMessage",
    "RunLogger",
    "quaternion_from_matrix",
    "quaternion_from_yaw",
    "read_log",
    "read_messages",
    "seconds_to_ns",
]

StrPath = str | PathLike[str]


def _qos_yaml(transient_local: bool) -> str:
    """``offered_qos_profiles`` channel metadata (required by the MCAP ros2 profile).

    Reliable, keep-last; ``/tf_static`` is transient-local (latched) with depth 1 so that
    ``ros2 bag play`` republishes it like a static broadcaster. Durations 0 = unspecified.
    """
    zero = "\n    sec: 0\n    nsec: 0"
    return (
        f"- history: 1\n  depth: {1 if transient_local else 10}\n  reliability: 1\n"
        f"  durability: {1 if transient_local else 2}\n"
        f"  deadline:{zero}\n  lifespan:{zero}\n  liveliness: 1\n"
        f"  liveliness_lease_duration:{zero}\n  avoid_ros_namespace_conventions: false\n"
    )


def seconds_to_ns(t: float) -> int:
    """Robot time in seconds -> integer nanoseconds (rounded). Rejects negative / NaN."""
    if not math.isfinite(t) or t < 0:
        raise ValueError(f"timestamp must be a finite, non-negative time in s, got {t!r}")
    return round(t * 1e9)


def quaternion_from_yaw(yaw: float) -> dict[str, float]:
    """Quaternion (x, y, z, w) of a rotation by ``yaw`` rad about the frame's z axis."""
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)}


def quaternion_from_matrix(R: np.ndarray) -> dict[str, float]:
    """Unit quaternion (x, y, z, w, with w >= 0) of a 3x3 rotation matrix."""
    x, y, z, w = _quaternion(np.asarray(R, dtype=float)[:3, :3].tolist())
    return {"x": x, "y": y, "z": z, "w": w}


def _quaternion(rows: list[list[float]]) -> tuple[float, float, float, float]:
    """(x, y, z, w), w >= 0, of the rotation whose first three rows (of at least three
    columns each) are ``rows``."""
    (r00, r01, r02, *_), (r10, r11, r12, *_), (r20, r21, r22, *_) = rows[:3]
    tr = r00 + r11 + r22
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        w, x = 0.25 * s, (r21 - r12) / s
        y, z = (r02 - r20) / s, (r10 - r01) / s
    elif r00 > r11 and r00 > r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        w, x = (r21 - r12) / s, 0.25 * s
        y, z = (r01 + r10) / s, (r02 + r20) / s
    elif r11 > r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        w, x = (r02 - r20) / s, (r01 + r10) / s
        y, z = 0.25 * s, (r12 + r21) / s
    else:
        s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
        w, x = (r10 - r01) / s, (r02 + r20) / s
        y, z = (r12 + r21) / s, 0.25 * s
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if w < 0:
        n = -n
    return x / n, y / n, z / n, w / n


def _floats(values: Iterable[float] | np.ndarray) -> list[float]:
    if type(values) is np.ndarray:
        if values.dtype.kind == "f":
            return values.ravel().tolist()
        return values.astype(float).ravel().tolist()
    if type(values) in (list, tuple):
        return [float(v) for v in values]  # type: ignore[union-attr]
    return np.asarray(values, dtype=float).ravel().tolist()


class RunLogger:
    """Writes one run's MCAP log (ROS 2 types, CDR) to ``path``.

    ``path`` may be a file (``.../run.mcap``) or a directory, in which case ``run.mcap``
    is written inside it (parents are created). Use as a context manager or call
    :meth:`close` in a ``finally`` block. All methods take the robot time ``t`` in s.
    Thread-safe: one lock serialises writes. Every typed helper also takes ``into=`` a
    list: it then appends its encoded message there instead of writing it, and
    :meth:`write_batch` writes such a list (messages of one time ``t``) in one call.

    The file is a complete, indexed MCAP after every chunk (see
    :mod:`~taskprio.logging.mcap_writer`): a chunk is written when ``flush_interval``
    seconds of wall-clock time have passed since the last one or it holds ``chunk_size``
    bytes, so a process killed without :meth:`close` loses about the last second.

    :param chunk_size: uncompressed chunk size in bytes before a chunk is written.
    :param flush_interval: wall-clock seconds between chunk writes (0: after every message).
    :param compression: ``"zstd"``, ``"lz4"`` or ``"none"``.
    """

    def __init__(
        self,
        path: StrPath,
        *,
        chunk_size: int = 1024 * 1024,
        flush_interval: float = 1.0,
        compression: str = "zstd",
    ) -> None:
        p = Path(path)
        if p.suffix != ".mcap":
            p = p / "run.mcap"
        p.parent.mkdir(parents=True, exist_ok=True)
        self.path: Path = p
        comp = {"zstd": "zstd", "lz4": "lz4", "none": ""}.get(compression)
        if comp is None:
            raise ValueError(f"compression must be 'zstd', 'lz4' or 'none', got "
                             f"{compression!r}")
        self._writer = McapFileWriter(p, profile="ros2", library="taskprio RunLogger",
                                      compression=comp)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, tuple[int, str]] = {}
        self._lock = threading.RLock()
        self._chunk_size = int(chunk_size)
        self._flush_interval = float(flush_interval)
        self._last_flush = time.monotonic()
        self._closed = False
        self._stamp_cache: tuple[float, tuple[int, int, int]] = (math.nan, (0, 0, 0))
        self._layouts: dict[tuple[FixedMessage, ...], PackedLayout] = {}
        atexit.register(self.close)

    # --- lifecycle ----------------------------------------------------------------------
    def __enter__(self) -> RunLogger:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.close()

    @property
    def closed(self) -> bool:
        """True once :meth:`close` has run."""
        return self._closed

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return self._writer.message_count

    def flush(self) -> None:
        """Write the chunk in progress; the file on disk is then complete up to here."""
        with self._lock:
            if self._closed:
                return
            self._writer.flush()
            self._last_flush = time.monotonic()

    def close(self) -> None:
        """Finalise the file (last chunk, summary, footer). Idempotent; safe in ``finally``."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            atexit.unregister(self.close)
            self._writer.close()

    # --- low level -------------------------------------------------------------------
    def _channel(self, topic: str, msg_type: str) -> int:
        entry = self._channels.get(topic)
        if entry is not None:
            if entry[1] != msg_type:
                raise ValueError(f"topic {topic} already carries {entry[1]}, not {msg_type}")
            return entry[0]
        schema_id = self._schemas.get(msg_type)
        if schema_id is None:
            schema_id = self._schemas[msg_type] = len(self._schemas) + 1
            self._writer.add_schema(schema_id, schema_name(msg_type), SchemaEncoding.ROS2,
                                    full_definition(msg_type).encode())
        cid = len(self._channels) + 1
        self._writer.add_channel(
            cid, topic, MessageEncoding.CDR, schema_id,
            {"offered_qos_profiles": _qos_yaml(topic == topics.TF_STATIC)})
        self._channels[topic] = (cid, msg_type)
        return cid

    def write_cdr(self, t: float, topic: str, msg_type: str, data: bytes) -> None:
        """Write one message already CDR-encoded (see :mod:`~taskprio.logging.cdr`).

        :param t: robot time, s (log and publish time).
        """
        self._write(seconds_to_ns(t), topic, msg_type, data)

    def _write(self, ns: int, topic: str, msg_type: str, data: bytes) -> None:
        with self._lock:
            entry = self._channels.get(topic)
            if entry is None or entry[1] != msg_type or self._closed:
                if self._closed:
                    raise RuntimeError(f"RunLogger for {self.path} is closed")
                entry = (self._channel(topic, msg_type), msg_type)
            writer = self._writer
            writer.add_message(entry[0], ns, ns, data)
            if (writer.chunk_bytes >= self._chunk_size
                    or time.monotonic() - self._last_flush >= self._flush_interval):
                self.flush()

    def write_batch(self, t: float, messages: Sequence[tuple[str, str, bytes]]) -> None:
        """Write ``(topic, msg_type, cdr_bytes)`` messages that share the robot time ``t``
        (s), in order, in one call: the same messages as one :meth:`write_cdr` each.

        The typed helpers fill such a list when given ``into=``; a logged state step
        of a mission (about 15-20 messages) is written this way. The chunk is written,
        if due, after the whole batch.
        """
        ns = seconds_to_ns(t)
        with self._lock:
            if self._closed:
                raise RuntimeError(f"RunLogger for {self.path} is closed")
            channels = self._channels
            packed: list[tuple[int, bytes]] = []
            for topic, msg_type, data in messages:
                entry = channels.get(topic)
                if entry is None or entry[1] != msg_type:
                    if packed:  # a new channel's records go after the messages before it
                        self._writer.add_messages(ns, packed)
                        packed = []
                    entry = (self._channel(topic, msg_type), msg_type)
                packed.append((entry[0], data))
            writer = self._writer
            writer.add_messages(ns, packed)
            if (writer.chunk_bytes >= self._chunk_size
                    or time.monotonic() - self._last_flush >= self._flush_interval):
                self.flush()

    def write_step(self, t: float, messages: tuple[FixedMessage, ...],
                   values: Sequence[Any]) -> None:
        """Write messages of fixed layout (see :mod:`~taskprio.logging.step`) that share
        the robot time ``t`` (s), in order, packed in one ``struct`` call: the same records
        as :meth:`write_batch` of ``message.encode(sec, nanosec, value)`` each.

        :param messages: the messages, a tuple of the (cached) objects of
            :mod:`~taskprio.logging.step`; each new combination is compiled once.
        :param values: one value per message, as its constructor describes.
        """
        ns, sec, nsec = self._stamp(t)
        with self._lock:
            if self._closed:
                raise RuntimeError(f"RunLogger for {self.path} is closed")
            layout = self._layouts.get(messages)
            if layout is None:
                layout = self._layout(messages)
            writer = self._writer
            try:
                if layout is None:  # a topic not seen before: register it in order, once
                    self.write_batch(t, [(m.topic, m.msg_type, m.encode(sec, nsec, v))
                                         for m, v in zip(messages, values, strict=True)])
                    return
                writer.add_packed_messages(ns, layout, [
                    m.args(sec, nsec, v) for m, v in zip(messages, values, strict=True)])
            except (struct.error, TypeError) as exc:  # nothing was written
                raise ValueError(f"values do not fit the messages "
                                 f"{[m.topic for m in messages]}: {exc}") from None
            if (writer.chunk_bytes >= self._chunk_size
                    or time.monotonic() - self._last_flush >= self._flush_interval):
                self.flush()

    def _layout(self, messages: tuple[FixedMessage, ...]) -> PackedLayout | None:
        """The packed layout of ``messages`` on their channels (kept), or ``None`` while a
        channel is missing."""
        ids = []
        for m in messages:
            entry = self._channels.get(m.topic)
            if entry is None:
                return None
            if entry[1] != m.msg_type:
                raise ValueError(f"topic {m.topic} already carries {entry[1]}, not "
                                 f"{m.msg_type}")
            ids.append(entry[0])
        layout = packed_layout(ids, [m.fmt for m in messages])
        if len(self._layouts) < 256:
            self._layouts[messages] = layout
        return layout

    def write(self, t: float, topic: str, msg_type: str, message: Mapping[str, Any]) -> None:
        """Write one message given as a (nested) dict; ``msg_type`` is ``pkg/Type``.

        :param t: robot time, s (log and publish time).
        """
        ns = seconds_to_ns(t)
        self._write(ns, topic, msg_type, cdr.encode(msg_type, message))

    def _emit(self, ns: int, topic: str, msg_type: str, data: bytes,
              into: list[tuple[str, str, bytes]] | None) -> None:
        """Write one message now, or append it to ``into`` for :meth:`write_batch`."""
        if into is None:
            self._write(ns, topic, msg_type, data)
        else:
            into.append((topic, msg_type, data))

    def _stamp(self, t: float) -> tuple[int, int, int]:
        """``(ns, sec, nanosec)`` of ``t``; the messages of one logged step share ``t``, so
        the last one is kept."""
        last, stamp = self._stamp_cache
        if t == last:
            return stamp
        ns = seconds_to_ns(t)
        stamp = (ns, ns // 1_000_000_000, ns % 1_000_000_000)
        self._stamp_cache = (t, stamp)
        return stamp

    # --- typed helpers ---------------------------------------------------------------
    def joint_states(
        self,
        t: float,
        names: Sequence[str],
        positions: Sequence[float] | np.ndarray,
        velocities: Sequence[float] | np.ndarray | None = None,
        topic: str = topics.JOINT_STATES,
        *,
        into: list[tuple[str, str, bytes]] | None = None,
    ) -> None:
        """sensor_msgs/JointState: positions (rad), velocities (rad/s), no efforts.

        Names as in the course stack: ``swiftpro/joint1..4``,
        ``turtlebot/kobuki/wheel_left_joint``, ``turtlebot/kobuki/wheel_right_joint``.
        """
        pos = _floats(positions)
        vel = [] if velocities is None else _floats(velocities)
        if len(pos) != len(names) or (vel and len(vel) != len(names)):
            raise ValueError("names, positions and velocities must have the same length")
        ns, sec, nsec = self._stamp(t)
        self._emit(ns, topic, "sensor_msgs/JointState",
                   cdr.encode_joint_state(sec, nsec, "", names, pos, vel), into)

    def odometry(
        self,
        t: float,
        topic: str,
        pose_xytheta: Sequence[float] | np.ndarray,
        twist_vw: Sequence[float] | np.ndarray = (0.0, 0.0),
        frame_id: str = topics.WORLD_FRAME,
        child_frame_id: str = topics.BASE_FRAME,
        z: float = 0.0,
        *,
        into: list[tuple[str, str, bytes]] | None = None,
    ) -> None:
        """nav_msgs/Odometry of the base.

        :param pose_xytheta: x, y (m) and yaw theta (rad) in ``frame_id`` (NED, yaw about z down).
        :param twist_vw: forward speed v (m/s) and yaw rate w (rad/s) in ``child_frame_id``.
        :param z: height of the base frame origin, m (0 = on the floor).
        """
        x, y, th = _floats(pose_xytheta)[:3]
        v, w = _floats(twist_vw)[:2]
        ns, sec, nsec = self._stamp(t)
        self._emit(ns, topic, "nav_msgs/Odometry", cdr.encode_odometry(
            sec, nsec, frame_id, child_frame_id,
            (x, y, float(z), 0.0, 0.0, math.sin(th / 2), math.cos(th / 2)),
            (v, 0.0, 0.0, 0.0, 0.0, w)), into)

    def transforms(
        self,
        t: float,
        frames: Iterable[tuple[str, str, np.ndarray]],
        topic: str = topics.TF,
        *,
        into: list[tuple[str, str, bytes]] | None = None,
    ) -> None:
        """tf2_msgs/TFMessage from ``(parent, child, 4x4 homogeneous matrix)`` triples (m)."""
        ns, sec, nsec = self._stamp(t)
        tfs = []
        for parent, child, M in frames:
            if type(M) is not np.ndarray or M.dtype != np.float64:
                M = np.asarray(M, dtype=float)
            if M.shape != (4, 4):
                raise ValueError(f"transform {parent}->{child} must be 4x4, got {M.shape}")
            rows = M.tolist()
            tfs.append((sec, nsec, parent, child,
                        (rows[0][3], rows[1][3], rows[2][3], *_quaternion(rows))))
        self._emit(ns, topic, "tf2_msgs/TFMessage", cdr.encode_tf_message(tfs), into)

    def static_transforms(self, t: float, frames: Iterable[tuple[str, str, np.ndarray]]) -> None:
        """Like :meth:`transforms`, on ``/tf_static`` (write once at the start)."""
        self.transforms(t, frames, topic=topics.TF_STATIC)

    def float_array(
        self,
        t: float,
        topic: str,
        values: Sequence[float] | np.ndarray,
        label: str | None = None,
        *,
        into: list[tuple[str, str, bytes]] | None = None,
    ) -> None:
        """std_msgs/Float64MultiArray with one layout dimension labelled ``label``.

        The label defaults to the field names of known command topics
        (e.g. ``"v,w,dq1,dq2,dq3,dq4"`` for ``/taskprio/cmd/zeta``), else ``"data"``.
        """
        data = _floats(values)
        lab = label if label is not None else topics.DEFAULT_LABELS.get(topic, "data")
        self._emit(self._stamp(t)[0], topic, "std_msgs/Float64MultiArray",
                   cdr.encode_float64_multi_array(lab, data), into)

    def scalar(self, t: float, topic: str, value: float, *,
               into: list[tuple[str, str, bytes]] | None = None) -> None:
        """std_msgs/Float64 (units are the topic's, e.g. m for ``/taskprio/ee_error_norm``)."""
        self._emit(self._stamp(t)[0], topic, "std_msgs/Float64",
                   cdr.encode_float64(float(value)), into)

    def flag(self, t: float, topic: str, value: bool, *,
             into: list[tuple[str, str, bytes]] | None = None) -> None:
        """std_msgs/Bool."""
        self._emit(self._stamp(t)[0], topic, "std_msgs/Bool", cdr.encode_bool(bool(value)),
                   into)

    def text(self, t: float, topic: str, value: str) -> None:
        """std_msgs/String."""
        self._write(self._stamp(t)[0], topic, "std_msgs/String", cdr.encode_string(str(value)))

    def pose(
        self,
        t: float,
        topic: str,
        position: Sequence[float] | np.ndarray,
        yaw: float = 0.0,
        frame_id: str = topics.WORLD_FRAME,
        *,
        into: list[tuple[str, str, bytes]] | None = None,
    ) -> None:
        """geometry_msgs/PoseStamped: position xyz (m) and yaw about z (rad) in ``frame_id``."""
        x, y, z = _floats(position)[:3]
        yaw = float(yaw)
        ns, sec, nsec = self._stamp(t)
        self._emit(ns, topic, "geometry_msgs/PoseStamped", cdr.encode_pose_stamped(
            sec, nsec, frame_id, (x, y, z, 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))),
            into)

    def tasks(
        self,
        t: float,
        names: Sequence[str],
        errors: Sequence[Sequence[float] | np.ndarray],
        activations: Sequence[float],
        *,
        into: list[tuple[str, str, bytes]] | None = None,
    ) -> None:
        """Per task: ``/taskprio/tasks/<name>/error`` and ``.../activation`` (0..1).

        Names are sanitised into ROS name tokens (:func:`topics.sanitize_name`).
        """
        if not (len(names) == len(errors) == len(activations)):
            raise ValueError("names, errors and activations must have the same length")
        encode_error, encode_activation = cdr.encode_float64_multi_array, cdr.encode_float64
        batch: list[tuple[str, str, bytes]] = [] if into is None else into
        for name, err, act in zip(names, errors, activations, strict=True):
            error_topic, activation_topic = _task_topics(name)
            batch.append((error_topic, "std_msgs/Float64MultiArray",
                          encode_error("error", _floats(err))))
            batch.append((activation_topic, "std_msgs/Float64", encode_activation(float(act))))
        if into is None:
            self.write_batch(t, batch)

    def compressed_image(
        self,
        t: float,
        topic: str,
        rgb: np.ndarray,
        quality: int = 80,
        frame_id: str = "turtlebot/kobuki/realsense_color",
    ) -> None:
        """sensor_msgs/CompressedImage (jpeg) of an RGB ``uint8`` HxWx3 image."""
        import cv2

        img = np.asarray(rgb)
        if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
            raise ValueError(f"expected uint8 HxWx3 RGB image, got {img.dtype} {img.shape}")
        ok, buf = cv2.imencode(
            ".jpg",
            cv2.cvtColor(img, cv2.COLOR_RGB2BGR),  # several times faster than a numpy copy
            [int(cv2.IMWRITE_JPEG_QUALITY), int(quality)],
        )
        if not ok:
            raise RuntimeError("JPEG encoding failed")
        ns, sec, nsec = self._stamp(t)
        self._write(ns, topic, "sensor_msgs/CompressedImage",
                    cdr.encode_compressed_image(sec, nsec, frame_id, "jpeg", buf.tobytes()))

    def laser_scan(
        self,
        t: float,
        topic: str,
        angle_min: float,
        angle_increment: float,
        ranges: Sequence[float] | np.ndarray,
        range_min: float,
        range_max: float,
        frame_id: str = "turtlebot/kobuki/rplidar",
        scan_time: float = 0.0,
    ) -> None:
        """sensor_msgs/LaserScan: angles in rad, ranges in m (inf/NaN for no return)."""
        r = _floats(ranges)
        angles = (float(angle_min), float(angle_min + angle_increment * max(len(r) - 1, 0)),
                  float(angle_increment), 0.0 if len(r) == 0 else float(scan_time) / len(r),
                  float(scan_time), float(range_min), float(range_max))
        ns, sec, nsec = self._stamp(t)
        self._write(ns, topic, "sensor_msgs/LaserScan",
                    cdr.encode_laser_scan(sec, nsec, frame_id, angles, r))

    def metadata(self, name: str, data: Mapping[str, Any]) -> None:
        """MCAP metadata record; values that are not strings are JSON-encoded."""
        md = {str(k): v if isinstance(v, str) else json.dumps(v) for k, v in data.items()}
        with self._lock:
            if self._closed:
                raise RuntimeError(f"RunLogger for {self.path} is closed")
            self._writer.add_metadata(name, md)
            self.flush()

    def joint_limits(
        self,
        lower: Sequence[float],
        upper: Sequence[float],
        names: Sequence[str] = topics.ARM_JOINTS,
    ) -> None:
        """Metadata ``joint_limits``: JSON lists ``names``, ``lower``, ``upper`` (rad)."""
        self.metadata(
            "joint_limits",
            {"names": list(names), "lower": _floats(lower), "upper": _floats(upper)},
        )


@functools.lru_cache(maxsize=256)
def _task_topics(name: str) -> tuple[str, str]:
    return topics.task_error_topic(name), topics.task_activation_topic(name)


# --- reading -------------------------------------------------------------------------


@dataclass(frozen=True)
class LoggedMessage:
    """One decoded message: ``t`` in s, ``log_time`` in ns, ``message`` the ROS 2 object."""

    topic: str
    schema: str
    log_time: int
    message: Any

    @property
    def t(self) -> float:
        """Log time in seconds."""
        return self.log_time * 1e-9


@dataclass
class LogContents:
    """Everything :func:`read_log` recovered from a file."""

    messages: list[LoggedMessage] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    #: False when the file ended before its footer (killed process, partial copy).
    complete: bool = False
    #: Description of the error that stopped reading, if any.
    error: str | None = None

    def topics(self) -> set[str]:
        """Topics that have at least one message."""
        return {m.topic for m in self.messages}


def _resolve(path: StrPath) -> Path:
    p = Path(path)
    if p.is_dir():
        p = p / "run.mcap"
    if not p.is_file():
        raise FileNotFoundError(f"no MCAP log at {p}")
    return p


def read_log(path: StrPath, topics: Iterable[str] | None = None) -> LogContents:
    """Decode a log, also a truncated one (no summary, partial last chunk).

    Records are read in file order; reading stops quietly at the first incomplete or
    corrupt record (``complete`` is then False). Messages are returned sorted by log time.

    :param path: ``.mcap`` file or run directory containing ``run.mcap``.
    :param topics: only decode these topics (default: all).
    """
    p = _resolve(path)
    wanted = None if topics is None else set(topics)
    out = LogContents()
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    factory = DecoderFactory()
    with open(p, "rb") as fh:
        try:
            for rec in StreamReader(fh, validate_crcs=True).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Metadata):
                    out.metadata[rec.name] = dict(rec.metadata)
                elif isinstance(rec, Message):
                    ch = channels.get(rec.channel_id)
                    if ch is None or (wanted is not None and ch.topic not in wanted):
                        continue
                    sc = schemas.get(ch.schema_id)
                    dec = factory.decoder_for(ch.message_encoding, sc)
                    msg = dec(rec.data) if dec is not None else rec.data
                    out.messages.append(
                        LoggedMessage(ch.topic, sc.name if sc else "", rec.log_time, msg)
                    )
            out.complete = True
        except Exception as exc:  # truncated / corrupt tail: keep what was read
            out.error = f"{type(exc).__name__}: {exc}"
    out.messages.sort(key=lambda m: m.log_time)
    return out


def read_messages(path: StrPath, topics: Iterable[str] | None = None) -> list[LoggedMessage]:
    """Decoded messages of a (possibly truncated) log, sorted by log time.

    :param path: ``.mcap`` file or run directory containing ``run.mcap``.
    :param topics: only these topics (default: all).
    """
    return read_log(path, topics).messages
