"""MCAP run log with ROS 2 message types (readable in Foxglove, PlotJuggler and ``ros2 bag``).

Every record is CDR-encoded with a ``ros2msg`` schema (see :mod:`.msgdefs`) and the file
carries the ``ros2`` profile. Timestamps are the robot's (simulated) time ``t`` in seconds;
they become ``header.stamp`` and the MCAP ``log_time``/``publish_time`` in nanoseconds.

Robustness: the writer closes a (small) chunk and flushes the file at least every
``flush_interval`` seconds of wall-clock time, so a process killed without
:meth:`RunLogger.close` loses at most that much. A logger that is garbage-collected or
left open at interpreter exit is closed by an ``atexit`` hook. :func:`read_messages` reads
files without a summary or with a truncated tail by scanning records sequentially and
stopping at the first incomplete one (the ``mcap recover`` CLI does the same for other
tools).
"""

from __future__ import annotations

import atexit
import contextlib
import json
import math
import threading
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from mcap_ros2._dynamic import serialize_dynamic
from mcap_ros2.decoder import DecoderFactory

from . import topics
from .msgdefs import full_definition, schema_name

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


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def quaternion_from_yaw(yaw: float) -> dict[str, float]:
    """Quaternion (x, y, z, w) of a rotation by ``yaw`` rad about the frame's z axis."""
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)}


def quaternion_from_matrix(R: np.ndarray) -> dict[str, float]:
    """Unit quaternion (x, y, z, w, with w >= 0) of a 3x3 rotation matrix."""
    R = np.asarray(R, dtype=float)[:3, :3]
    tr = float(np.trace(R))
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        w, x = 0.25 * s, (R[2, 1] - R[1, 2]) / s
        y, z = (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        w, x = (R[2, 1] - R[1, 2]) / s, 0.25 * s
        y, z = (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        w, x = (R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s
        y, z = 0.25 * s, (R[1, 2] + R[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        w, x = (R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s
        y, z = (R[1, 2] + R[2, 1]) / s, 0.25 * s
    q = np.array([x, y, z, w])
    q /= np.linalg.norm(q)
    if q[3] < 0:
        q = -q
    return {"x": float(q[0]), "y": float(q[1]), "z": float(q[2]), "w": float(q[3])}


def _floats(values: Iterable[float] | np.ndarray) -> list[float]:
    return [float(v) for v in np.asarray(values, dtype=float).ravel()]


class RunLogger:
    """Writes one run's MCAP log (ROS 2 types, CDR) to ``path``.

    ``path`` may be a file (``.../run.mcap``) or a directory, in which case ``run.mcap``
    is written inside it (parents are created). Use as a context manager or call
    :meth:`close` in a ``finally`` block. All methods take the robot time ``t`` in s.
    Thread-safe: one lock serialises writes.

    :param chunk_size: uncompressed chunk size in bytes before a chunk is closed.
    :param flush_interval: wall-clock seconds between forced chunk flushes (0: every message).
    :param compression: ``"zstd"``, ``"lz4"`` or ``"none"``.
    """

    def __init__(
        self,
        path: StrPath,
        *,
        chunk_size: int = 128 * 1024,
        flush_interval: float = 1.0,
        compression: str = "zstd",
    ) -> None:
        p = Path(path)
        if p.suffix != ".mcap":
            p = p / "run.mcap"
        p.parent.mkdir(parents=True, exist_ok=True)
        self.path: Path = p
        comp = {
            "zstd": CompressionType.ZSTD,
            "lz4": CompressionType.LZ4,
            "none": CompressionType.NONE,
        }[compression]
        self._fh: BinaryIO = open(p, "wb")  # noqa: SIM115 - closed in close()
        self._writer = McapWriter(self._fh, chunk_size=chunk_size, compression=comp)
        self._writer.start(profile="ros2", library="taskprio RunLogger (mcap python)")
        self._fh.flush()
        self._schemas: dict[str, int] = {}
        self._encoders: dict[str, Any] = {}
        self._channels: dict[str, tuple[int, str]] = {}
        self._seq: dict[str, int] = {}
        self._lock = threading.RLock()
        self._flush_interval = float(flush_interval)
        self._last_flush = time.monotonic()
        self._closed = False
        self.message_count = 0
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

    def flush(self) -> None:
        """Close the current chunk and flush everything written so far to the OS."""
        with self._lock:
            if self._closed:
                return
            self._writer.flush()
            self._last_flush = time.monotonic()

    def close(self) -> None:
        """Finalise the file (summary, indexes, footer). Idempotent; safe in ``finally``."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            atexit.unregister(self.close)
            try:
                self._writer.finish()
            finally:
                self._fh.close()

    # --- low level -------------------------------------------------------------------
    def _channel(self, topic: str, msg_type: str) -> int:
        if topic in self._channels:
            cid, typ = self._channels[topic]
            if typ != msg_type:
                raise ValueError(f"topic {topic} already carries {typ}, not {msg_type}")
            return cid
        if msg_type not in self._schemas:
            text = full_definition(msg_type)
            name = schema_name(msg_type)
            self._schemas[msg_type] = self._writer.register_schema(
                name, SchemaEncoding.ROS2, text.encode()
            )
            self._encoders[msg_type] = serialize_dynamic(name, text)[name]
        cid = self._writer.register_channel(
            topic=topic,
            message_encoding=MessageEncoding.CDR,
            schema_id=self._schemas[msg_type],
            metadata={"offered_qos_profiles": _qos_yaml(topic == topics.TF_STATIC)},
        )
        self._channels[topic] = (cid, msg_type)
        return cid

    def write(self, t: float, topic: str, msg_type: str, message: Mapping[str, Any]) -> None:
        """Write one message given as a (nested) dict; ``msg_type`` is ``pkg/Type``.

        :param t: robot time, s (log and publish time).
        """
        ns = seconds_to_ns(t)
        with self._lock:
            if self._closed:
                raise RuntimeError(f"RunLogger for {self.path} is closed")
            cid = self._channel(topic, msg_type)
            data = self._encoders[msg_type](message)
            seq = self._seq.get(topic, 0)
            self._seq[topic] = seq + 1
            self._writer.add_message(
                channel_id=cid, log_time=ns, publish_time=ns, data=data, sequence=seq
            )
            self.message_count += 1
            now = time.monotonic()
            if now - self._last_flush >= self._flush_interval:
                self._writer.flush()
                self._last_flush = now

    @staticmethod
    def _header(t: float, frame_id: str) -> dict[str, Any]:
        return {"stamp": _stamp(seconds_to_ns(t)), "frame_id": frame_id}

    # --- typed helpers ---------------------------------------------------------------
    def joint_states(
        self,
        t: float,
        names: Sequence[str],
        positions: Sequence[float] | np.ndarray,
        velocities: Sequence[float] | np.ndarray | None = None,
        topic: str = topics.JOINT_STATES,
    ) -> None:
        """sensor_msgs/JointState: positions (rad), velocities (rad/s), no efforts.

        Names as in the course stack: ``swiftpro/joint1..4``,
        ``turtlebot/kobuki/wheel_left_joint``, ``turtlebot/kobuki/wheel_right_joint``.
        """
        pos = _floats(positions)
        vel = [] if velocities is None else _floats(velocities)
        if len(pos) != len(names) or (vel and len(vel) != len(names)):
            raise ValueError("names, positions and velocities must have the same length")
        self.write(
            t,
            topic,
            "sensor_msgs/JointState",
            {
                "header": self._header(t, ""),
                "name": list(names),
                "position": pos,
                "velocity": vel,
                "effort": [],
            },
        )

    def odometry(
        self,
        t: float,
        topic: str,
        pose_xytheta: Sequence[float] | np.ndarray,
        twist_vw: Sequence[float] | np.ndarray = (0.0, 0.0),
        frame_id: str = topics.WORLD_FRAME,
        child_frame_id: str = topics.BASE_FRAME,
        z: float = 0.0,
    ) -> None:
        """nav_msgs/Odometry of the base.

        :param pose_xytheta: x, y (m) and yaw theta (rad) in ``frame_id`` (NED, yaw about z down).
        :param twist_vw: forward speed v (m/s) and yaw rate w (rad/s) in ``child_frame_id``.
        :param z: height of the base frame origin, m (0 = on the floor).
        """
        x, y, th = _floats(pose_xytheta)[:3]
        v, w = _floats(twist_vw)[:2]
        self.write(
            t,
            topic,
            "nav_msgs/Odometry",
            {
                "header": self._header(t, frame_id),
                "child_frame_id": child_frame_id,
                "pose": {
                    "pose": {
                        "position": {"x": x, "y": y, "z": float(z)},
                        "orientation": quaternion_from_yaw(th),
                    },
                    "covariance": [0.0] * 36,
                },
                "twist": {
                    "twist": {
                        "linear": {"x": v, "y": 0.0, "z": 0.0},
                        "angular": {"x": 0.0, "y": 0.0, "z": w},
                    },
                    "covariance": [0.0] * 36,
                },
            },
        )

    def transforms(
        self,
        t: float,
        frames: Iterable[tuple[str, str, np.ndarray]],
        topic: str = topics.TF,
    ) -> None:
        """tf2_msgs/TFMessage from ``(parent, child, 4x4 homogeneous matrix)`` triples (m)."""
        tfs = []
        for parent, child, M in frames:
            M = np.asarray(M, dtype=float)
            if M.shape != (4, 4):
                raise ValueError(f"transform {parent}->{child} must be 4x4, got {M.shape}")
            tx, ty, tz = (float(v) for v in M[:3, 3])
            tfs.append(
                {
                    "header": self._header(t, parent),
                    "child_frame_id": child,
                    "transform": {
                        "translation": {"x": tx, "y": ty, "z": tz},
                        "rotation": quaternion_from_matrix(M[:3, :3]),
                    },
                }
            )
        self.write(t, topic, "tf2_msgs/TFMessage", {"transforms": tfs})

    def static_transforms(self, t: float, frames: Iterable[tuple[str, str, np.ndarray]]) -> None:
        """Like :meth:`transforms`, on ``/tf_static`` (write once at the start)."""
        self.transforms(t, frames, topic=topics.TF_STATIC)

    def float_array(
        self,
        t: float,
        topic: str,
        values: Sequence[float] | np.ndarray,
        label: str | None = None,
    ) -> None:
        """std_msgs/Float64MultiArray with one layout dimension labelled ``label``.

        The label defaults to the field names of known command topics
        (e.g. ``"v,w,dq1,dq2,dq3,dq4"`` for ``/taskprio/cmd/zeta``), else ``"data"``.
        """
        data = _floats(values)
        lab = label if label is not None else topics.DEFAULT_LABELS.get(topic, "data")
        self.write(
            t,
            topic,
            "std_msgs/Float64MultiArray",
            {
                "layout": {
                    "dim": [{"label": lab, "size": len(data), "stride": len(data)}],
                    "data_offset": 0,
                },
                "data": data,
            },
        )

    def scalar(self, t: float, topic: str, value: float) -> None:
        """std_msgs/Float64 (units are the topic's, e.g. m for ``/taskprio/ee_error_norm``)."""
        self.write(t, topic, "std_msgs/Float64", {"data": float(value)})

    def flag(self, t: float, topic: str, value: bool) -> None:
        """std_msgs/Bool."""
        self.write(t, topic, "std_msgs/Bool", {"data": bool(value)})

    def text(self, t: float, topic: str, value: str) -> None:
        """std_msgs/String."""
        self.write(t, topic, "std_msgs/String", {"data": str(value)})

    def pose(
        self,
        t: float,
        topic: str,
        position: Sequence[float] | np.ndarray,
        yaw: float = 0.0,
        frame_id: str = topics.WORLD_FRAME,
    ) -> None:
        """geometry_msgs/PoseStamped: position xyz (m) and yaw about z (rad) in ``frame_id``."""
        x, y, z = _floats(position)[:3]
        self.write(
            t,
            topic,
            "geometry_msgs/PoseStamped",
            {
                "header": self._header(t, frame_id),
                "pose": {
                    "position": {"x": x, "y": y, "z": z},
                    "orientation": quaternion_from_yaw(float(yaw)),
                },
            },
        )

    def tasks(
        self,
        t: float,
        names: Sequence[str],
        errors: Sequence[Sequence[float] | np.ndarray],
        activations: Sequence[float],
    ) -> None:
        """Per task: ``/taskprio/tasks/<name>/error`` and ``.../activation`` (0..1).

        Names are sanitised into ROS name tokens (:func:`topics.sanitize_name`).
        """
        if not (len(names) == len(errors) == len(activations)):
            raise ValueError("names, errors and activations must have the same length")
        for name, err, act in zip(names, errors, activations, strict=True):
            self.float_array(t, topics.task_error_topic(name), err, label="error")
            self.scalar(t, topics.task_activation_topic(name), float(act))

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
            np.ascontiguousarray(img[:, :, ::-1]),
            [int(cv2.IMWRITE_JPEG_QUALITY), int(quality)],
        )
        if not ok:
            raise RuntimeError("JPEG encoding failed")
        self.write(
            t,
            topic,
            "sensor_msgs/CompressedImage",
            {"header": self._header(t, frame_id), "format": "jpeg", "data": buf.tobytes()},
        )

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
        self.write(
            t,
            topic,
            "sensor_msgs/LaserScan",
            {
                "header": self._header(t, frame_id),
                "angle_min": float(angle_min),
                "angle_max": float(angle_min + angle_increment * max(len(r) - 1, 0)),
                "angle_increment": float(angle_increment),
                "time_increment": 0.0 if len(r) == 0 else float(scan_time) / len(r),
                "scan_time": float(scan_time),
                "range_min": float(range_min),
                "range_max": float(range_max),
                "ranges": r,
                "intensities": [],
            },
        )

    def metadata(self, name: str, data: Mapping[str, Any]) -> None:
        """MCAP metadata record; values that are not strings are JSON-encoded."""
        md = {str(k): v if isinstance(v, str) else json.dumps(v) for k, v in data.items()}
        with self._lock:
            if self._closed:
                raise RuntimeError(f"RunLogger for {self.path} is closed")
            self._writer.add_metadata(name, md)
            self._writer.flush()
            self._last_flush = time.monotonic()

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
