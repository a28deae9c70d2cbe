"""RunLogger / read_messages: round trip, ROS 2 schema validity, truncation, bad inputs."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from taskprio.logging import RunLogger, read_log, read_messages, repair_log, topics
from taskprio.logging.msgdefs import DEFINITIONS, SEPARATOR, full_definition, schema_name


def _rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def _quat_to_matrix(q: object) -> np.ndarray:
    x, y, z, w = q.x, q.y, q.z, q.w  # type: ignore[attr-defined]
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


JOINTS = [*topics.ARM_JOINTS, *topics.WHEEL_JOINTS]


def _write_everything(path: Path, n: int = 20, dt: float = 0.05) -> Path:
    """One message of every kind per step; returns the mcap path."""
    T = np.eye(4)
    T[:3, :3] = _rot_z(0.7) @ _rot_x(2.9)  # near-180 deg: exercises the quaternion branches
    T[:3, 3] = [0.0507, 0.0, -0.198]
    img = np.zeros((48, 64, 3), np.uint8)
    img[:, :32] = (255, 0, 0)  # left half red
    with RunLogger(path) as log:
        log.metadata("mission", {"name": "D", "n_targets": 4})
        log.joint_limits([-1.5, -1.5, -1.5, -1.5], [1.5, 0.05, 0.05, 1.5])
        log.static_transforms(0.0, [("turtlebot/kobuki/base_footprint", "swiftpro/base", T)])
        for k in range(n):
            t = 1.0 + k * dt
            q = np.linspace(0.1, 0.4, 6) * k
            log.joint_states(t, JOINTS, q, np.full(6, 0.5))
            log.odometry(t, topics.ODOM, [k * 0.1, -k * 0.05, 0.01 * k], [0.2, -0.1])
            log.odometry(t, topics.ODOM_GROUND_TRUTH, [k * 0.1, -k * 0.05, 0.01 * k], [0.2, 0])
            log.transforms(t, [("world_ned", "turtlebot/kobuki/base_footprint", T)])
            log.float_array(t, topics.CMD_ZETA, np.arange(6) * 0.1 + k)
            log.float_array(t, topics.CMD_WHEELS, [1.0, 2.0])
            log.scalar(t, topics.EE_ERROR_NORM, 1.0 / (k + 1))
            log.flag(t, topics.PUMP_STATE, k % 2 == 0)
            log.text(t, topics.MISSION_STATUS, f"step {k}")
            log.pose(t, topics.EE_POSE, [1.0, 2.0, -0.2 - k * 0.01], yaw=0.3)
            log.tasks(t, ["EE position", "Joint limit q1"], [np.ones(3) * k, [0.0]], [1.0, 0.0])
            log.compressed_image(t, topics.CAMERA_COMPRESSED, img, quality=90)
            log.laser_scan(
                t, topics.LIDAR, -math.pi, 2 * math.pi / 360, np.full(360, 2.5), 0.15, 12
            )
    return log.path


@pytest.fixture(scope="module")
def full_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _write_everything(tmp_path_factory.mktemp("run"))


def test_directory_path_gets_run_mcap(full_log: Path) -> None:
    assert full_log.name == "run.mcap" and full_log.is_file()


def test_round_trip_values_types_timestamps(full_log: Path) -> None:
    log = read_log(full_log)
    assert log.complete and log.error is None
    by: dict[str, list] = {}
    for m in log.messages:
        by.setdefault(m.topic, []).append(m)
    n = 20
    for tp in (topics.JOINT_STATES, topics.ODOM, topics.CMD_ZETA, topics.EE_POSE, topics.LIDAR):
        assert len(by[tp]) == n, tp
    assert [m.log_time for m in log.messages] == sorted(m.log_time for m in log.messages)

    js = by[topics.JOINT_STATES][3]
    assert js.schema == "sensor_msgs/msg/JointState"
    assert js.log_time == round((1.0 + 3 * 0.05) * 1e9)
    assert js.message.header.stamp.sec == 1
    assert js.message.header.stamp.nanosec == 150_000_000
    assert list(js.message.name) == JOINTS
    np.testing.assert_allclose(js.message.position, np.linspace(0.1, 0.4, 6) * 3)
    np.testing.assert_allclose(js.message.velocity, 0.5)

    od = by[topics.ODOM][5].message
    assert od.header.frame_id == "world_ned"
    assert od.child_frame_id == topics.BASE_FRAME
    assert (od.pose.pose.position.x, od.pose.pose.position.y) == pytest.approx((0.5, -0.25))
    yaw = 2 * math.atan2(od.pose.pose.orientation.z, od.pose.pose.orientation.w)
    assert yaw == pytest.approx(0.05)
    assert (od.twist.twist.linear.x, od.twist.twist.angular.z) == pytest.approx((0.2, -0.1))
    assert len(od.pose.covariance) == 36
    assert by[topics.ODOM_GROUND_TRUTH][0].schema == "nav_msgs/msg/Odometry"

    z = by[topics.CMD_ZETA][2].message
    np.testing.assert_allclose(z.data, np.arange(6) * 0.1 + 2)
    assert z.layout.dim[0].label == "v,w,dq1,dq2,dq3,dq4"
    assert z.layout.dim[0].size == 6
    assert by[topics.CMD_WHEELS][0].message.layout.dim[0].label == "left,right"

    assert by[topics.EE_ERROR_NORM][1].message.data == pytest.approx(0.5)
    assert by[topics.PUMP_STATE][0].message.data is True
    assert by[topics.PUMP_STATE][1].message.data is False
    assert by[topics.MISSION_STATUS][4].message.data == "step 4"

    pose = by[topics.EE_POSE][2].message
    assert pose.header.frame_id == "world_ned"
    assert (pose.pose.position.x, pose.pose.position.z) == pytest.approx((1.0, -0.22))
    assert 2 * math.atan2(pose.pose.orientation.z, pose.pose.orientation.w) == pytest.approx(0.3)

    err = by["/taskprio/tasks/ee_position/error"][4].message
    np.testing.assert_allclose(err.data, [4.0, 4.0, 4.0])
    assert err.layout.dim[0].label == "error"
    assert by["/taskprio/tasks/joint_limit_q1/activation"][0].message.data == 0.0
    assert by["/taskprio/tasks/ee_position/activation"][0].message.data == 1.0

    im = by[topics.CAMERA_COMPRESSED][0].message
    assert im.format == "jpeg"
    bgr = cv2.imdecode(np.frombuffer(bytes(im.data), np.uint8), cv2.IMREAD_COLOR)
    assert bgr.shape == (48, 64, 3)
    assert bgr[24, 8, 2] > 200 and bgr[24, 8, 0] < 60  # still red on the left (BGR order)
    assert bgr[24, 56].max() < 60

    scan = by[topics.LIDAR][0].message
    assert len(scan.ranges) == 360
    assert scan.angle_max == pytest.approx(-math.pi + 359 * 2 * math.pi / 360, abs=1e-5)
    assert scan.range_min == pytest.approx(0.15)


def test_transforms_and_metadata(full_log: Path) -> None:
    log = read_log(full_log)
    tf = next(m for m in log.messages if m.topic == topics.TF).message.transforms[0]
    assert tf.header.frame_id == "world_ned"
    assert tf.child_frame_id == topics.BASE_FRAME
    R = _rot_z(0.7) @ _rot_x(2.9)
    np.testing.assert_allclose(_quat_to_matrix(tf.transform.rotation), R, atol=1e-12)
    tr = tf.transform.translation
    assert (tr.x, tr.y, tr.z) == pytest.approx((0.0507, 0.0, -0.198))
    static = [m for m in log.messages if m.topic == topics.TF_STATIC]
    assert len(static) == 1 and static[0].log_time == 0
    assert log.metadata["mission"] == {"name": "D", "n_targets": "4"}
    assert log.metadata["joint_limits"]["upper"] == "[1.5, 0.05, 0.05, 1.5]"


def test_file_is_valid_ros2_mcap(full_log: Path) -> None:
    """Indexed reading with mcap + mcap_ros2's decoder; profile, encodings, definitions."""
    with open(full_log, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == len(read_messages(full_log))
        assert len(summary.chunk_indexes) >= 1
        for ch in summary.channels.values():
            assert ch.message_encoding == "cdr"
            assert "offered_qos_profiles" in ch.metadata
        for sc in summary.schemas.values():
            assert sc.encoding == "ros2msg"
            assert sc.name.count("/msg/") == 1
        n = sum(1 for _ in reader.iter_decoded_messages())
        assert n == summary.statistics.message_count
    odom = full_definition("nav_msgs/msg/Odometry")
    assert f"{SEPARATOR}\nMSG: geometry_msgs/Pose\n" in odom
    assert odom.count("MSG: std_msgs/Header") == 1
    assert odom.startswith("std_msgs/Header header\nstring child_frame_id\n")


def test_definitions_match_ros2_humble() -> None:
    """Our definitions equal rosbags' ROS 2 Humble ones (the text rosbag2 writes)."""
    typesys = pytest.importorskip("rosbags.typesys")
    store = typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)
    for name in DEFINITIONS:
        theirs, _ = store.generate_msgdef(schema_name(name), ros_version=2)
        assert full_definition(name).strip() == theirs.strip(), name


def test_readable_by_rosbags_rosbag2_reader(full_log: Path) -> None:
    """An independent ros2 bag reader (rosbags) opens the file and decodes every message."""
    rosbag2 = pytest.importorskip("rosbags.rosbag2")
    typesys = pytest.importorskip("rosbags.typesys")
    store = typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)
    with rosbag2.Reader(full_log) as reader:
        count = 0
        for conn, _t, raw in reader.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            count += 1
            if conn.topic == topics.CMD_ZETA:
                assert msg.layout.dim[0].label == "v,w,dq1,dq2,dq3,dq4"
        assert count == reader.message_count == len(read_messages(full_log))


@pytest.mark.parametrize("fraction", [0.3, 0.6, 0.9, 0.999])
def test_truncated_file_still_readable(tmp_path: Path, fraction: float) -> None:
    path = tmp_path / "run.mcap"
    with RunLogger(path, chunk_size=4096) as log:
        for k in range(2000):
            log.scalar(k * 0.01, topics.EE_ERROR_NORM, float(k))
            log.float_array(k * 0.01, topics.CMD_ZETA, np.full(6, float(k)))
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * fraction)])
    log_cut = read_log(cut)
    assert not log_cut.complete and log_cut.error
    vals = [m.message.data for m in log_cut.messages if m.topic == topics.EE_ERROR_NORM]
    assert len(vals) > 0.7 * fraction * 2000
    assert vals == [float(k) for k in range(len(vals))]  # an intact prefix


def test_unclosed_killed_process_keeps_data(tmp_path: Path) -> None:
    """Exit without close or atexit (os._exit): the file is complete up to the last chunk."""
    path = tmp_path / "run.mcap"
    script = textwrap.dedent(
        f"""
        import os, time
        from taskprio.logging import RunLogger
        log = RunLogger({str(path)!r}, flush_interval=0.0)
        for k in range(500):
            log.scalar(k * 0.01, "/taskprio/ee_error_norm", float(k))
        os._exit(0)
        """
    )
    subprocess.run([sys.executable, "-c", script], check=True, timeout=60)
    log = read_log(path)
    assert log.complete
    assert len(log.messages) == 500
    with open(path, "rb") as fh:  # the indexed reader needs the summary and footer
        reader = make_reader(fh)
        assert reader.get_summary().statistics.message_count == 500
        assert sum(1 for _ in reader.iter_messages()) == 500


def test_sigkill_loses_at_most_about_the_last_second(tmp_path: Path) -> None:
    """Messages stamped with wall-clock time for 2.5 s, then SIGKILL: the indexed readers
    see everything up to about 1 s (the chunk interval) before the kill."""
    path = tmp_path / "run.mcap"
    script = textwrap.dedent(
        f"""
        import os, signal, time
        from taskprio.logging import RunLogger
        log = RunLogger({str(path)!r})
        t0 = time.monotonic()
        while (t := time.monotonic() - t0) < 2.5:
            log.scalar(t, "/taskprio/ee_error_norm", t)
            time.sleep(0.002)
        os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    proc = subprocess.run([sys.executable, "-c", script], check=False, timeout=60)
    assert proc.returncode == -9
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        times = [m.log_time * 1e-9 for _, _, m in reader.iter_messages()]
    assert times and times == sorted(times)
    assert times[-1] > 2.5 - 1.0 - 0.7  # one chunk interval, and slack for a busy machine
    rosbag2 = pytest.importorskip("rosbags.rosbag2")
    with rosbag2.Reader(path) as bag:
        assert bag.message_count == len(times)


def test_repair_rewrites_a_cut_file_as_a_complete_one(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    with RunLogger(path, chunk_size=4096) as log:
        log.metadata("mission", {"name": "G"})
        for k in range(2000):
            log.scalar(k * 0.01, topics.EE_ERROR_NORM, float(k))
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])  # a partial copy: no summary, no footer
    with open(path, "rb") as fh, pytest.raises(Exception):  # noqa: B017
        list(make_reader(fh).iter_messages())
    result = repair_log(tmp_path)
    assert not result.was_complete and result.backup is not None and result.backup.exists()
    assert 500 < result.messages < 2000
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        values = [m.data for _, _, _, m in reader.iter_decoded_messages()]
    assert values == [float(k) for k in range(result.messages)]  # an intact prefix
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["killed"] and summary["mission"] == "G" and not summary["success"]
    again = repair_log(path)
    assert again.was_complete and again.messages == result.messages
    with pytest.raises(ValueError, match="not an MCAP"):
        (tmp_path / "x.mcap").write_bytes(b"hello")
        repair_log(tmp_path / "x.mcap")


def test_interrupt_then_close_in_finally(tmp_path: Path) -> None:
    log = RunLogger(tmp_path)
    with pytest.raises(KeyboardInterrupt):
        try:
            for k in range(100):
                log.scalar(k * 0.1, topics.EE_ERROR_NORM, k)
                if k == 49:
                    raise KeyboardInterrupt
        finally:
            log.close()
    log.close()  # idempotent
    got = read_log(tmp_path)
    assert got.complete and len(got.messages) == 50


def test_periodic_flush_makes_bytes_visible(tmp_path: Path) -> None:
    log = RunLogger(tmp_path / "a.mcap", flush_interval=0.0)
    log.scalar(0.0, topics.EE_ERROR_NORM, 1.0)
    snapshot = tmp_path / "snap.mcap"
    shutil.copy(log.path, snapshot)  # copy while the writer is still open
    assert len(read_messages(snapshot)) == 1
    log.close()


def test_bad_inputs(tmp_path: Path) -> None:
    with RunLogger(tmp_path / "x.mcap") as log:
        with pytest.raises(ValueError, match="non-negative"):
            log.scalar(-1.0, topics.EE_ERROR_NORM, 0.0)
        with pytest.raises(ValueError, match="finite"):
            log.scalar(float("nan"), topics.EE_ERROR_NORM, 0.0)
        log.scalar(0.0, "/a", 1.0)
        with pytest.raises(ValueError, match="already carries"):
            log.flag(0.0, "/a", True)
        with pytest.raises(ValueError, match="same length"):
            log.joint_states(0.0, ["a", "b"], [1.0], [1.0])
        with pytest.raises(ValueError, match="4x4"):
            log.transforms(0.0, [("a", "b", np.eye(3))])
        with pytest.raises(ValueError, match="uint8"):
            log.compressed_image(0.0, "/img", np.zeros((4, 4, 3), np.float32))
        with pytest.raises(ValueError, match="same length"):
            log.tasks(0.0, ["a"], [], [1.0])
    with pytest.raises(RuntimeError, match="closed"):
        log.scalar(1.0, "/a", 1.0)
    with pytest.raises(FileNotFoundError, match="nope"):
        read_messages(tmp_path / "nope.mcap")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match=r"run\.mcap"):
        read_messages(tmp_path / "empty")
    with pytest.raises(FileNotFoundError, match="missing_dir"):
        read_messages(tmp_path / "missing_dir")


def test_read_topics_filter(full_log: Path) -> None:
    msgs = read_messages(full_log, topics=[topics.EE_ERROR_NORM])
    assert {m.topic for m in msgs} == {topics.EE_ERROR_NORM}
    assert msgs[0].t == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("name", "token"),
    [
        ("EE position", "ee_position"),
        ("Joint limit q1", "joint_limit_q1"),
        ("  obstacle/avoid-ance!! ", "obstacle_avoid_ance"),
        ("2nd task", "t_2nd_task"),
        ("***", "t_unnamed"),
    ],
)
def test_sanitize_name(name: str, token: str) -> None:
    assert topics.sanitize_name(name) == token
    assert topics.task_error_topic(name) == f"/taskprio/tasks/{token}/error"
    assert topics.task_activation_topic(name) == f"/taskprio/tasks/{token}/activation"


@pytest.mark.parametrize("records", [[], [(5, 10)], [(1, 0), (2**60, 3), (7, 99)]])
def test_message_index_records_match_mcaps_own(records: list[tuple[int, int]]) -> None:
    from mcap.data_stream import RecordBuilder
    from mcap.records import MessageIndex

    from taskprio.logging.mcap_writer import _message_index

    builder = RecordBuilder()
    MessageIndex(channel_id=7, records=records).write(builder)
    assert _message_index(7, records) == builder.end()


def _one_step(log: RunLogger, t: float, into: list | None) -> None:
    """Every typed helper a mission's state step uses, once (twice for a new channel)."""
    kw = {} if into is None else {"into": into}
    log.joint_states(t, ["a", "b"], [0.1, -0.2], [0.0, 0.5], **kw)
    log.odometry(t, topics.ODOM, [1.0, 2.0, 0.3], [0.2, -0.1], **kw)
    T = np.eye(4)
    T[:3, 3] = [0.5, -0.25, 0.1]
    log.transforms(t, [(topics.WORLD_FRAME, topics.BASE_FRAME, T)], **kw)
    log.float_array(t, topics.CMD_ZETA, np.arange(6.0) * t, **kw)
    log.pose(t, topics.EE_POSE, [0.1, 0.2, 0.3], 0.7, **kw)
    log.flag(t, topics.PUMP_STATE, t > 0.05, **kw)
    log.tasks(t, ["ee_position", "JointLimit q1"], [[0.1, 0.2, 0.3], [0.01]], [1.0, 0.0],
              **kw)
    log.scalar(t, topics.EE_ERROR_NORM, 0.25 * t, **kw)
    if t > 0.05:  # a channel first seen in the middle of the run (and of a step)
        log.float_array(t, "/late/topic", [t], **kw)
        log.scalar(t, "/late/scalar", t, **kw)


def test_write_batch_writes_the_same_messages_as_one_call_each(tmp_path: Path) -> None:
    """A state step through write_batch: the same channels, schemas, times, sequence
    numbers and bytes as the typed helpers writing one message each."""
    logs = {}
    for mode in ("single", "batch"):
        with RunLogger(tmp_path / mode / "run.mcap") as log:
            for k in range(5):
                t = 0.02 * k
                if mode == "single":
                    _one_step(log, t, None)
                else:
                    batch: list = []
                    _one_step(log, t, batch)
                    log.write_batch(t, batch)
        with open(tmp_path / mode / "run.mcap", "rb") as fh:
            logs[mode] = [(s.name, c.id, c.topic, m.log_time, m.publish_time, m.sequence,
                           m.data) for s, c, m in make_reader(fh).iter_messages()]
    assert len(logs["single"]) == 5 * 11 + 2 * 2  # 11 a step, 2 late ones in the last 2
    assert logs["batch"] == logs["single"]
    with RunLogger(tmp_path / "closed.mcap") as log:
        log.scalar(0.0, "/x", 1.0)
    with pytest.raises(RuntimeError, match="closed"):
        log.write_batch(0.1, [("/x", "std_msgs/Float64", b"\0" * 12)])
    with RunLogger(tmp_path / "clash.mcap") as log:
        log.scalar(0.0, "/x", 1.0)
        with pytest.raises(ValueError, match="already carries"):
            log.write_batch(0.1, [("/x", "std_msgs/Bool", b"\0\1\0\0\1")])
