"""A logged step packed in one struct call (``RunLogger.write_step``) writes exactly the
records of the typed helpers, one call a message: bytes, times, sequence numbers, channels."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from taskprio.logging import RunLogger, read_log, topics
from taskprio.logging.step import (
    bool_message,
    float64_message,
    float_array_message,
    joint_state_message,
    odometry_message,
    pose_message,
    pose_values,
    tf_message,
    transform_values,
)

NAMES = (*topics.ARM_JOINTS, *topics.WHEEL_JOINTS)
FRAMES = ((topics.WORLD_FRAME, topics.BASE_FRAME), (topics.WORLD_FRAME, topics.EE_FRAME))


def _records(path: Path) -> list[tuple]:
    with open(path, "rb") as fh:
        return [(c.topic, s.name, m.log_time, m.publish_time, m.sequence, bytes(m.data))
                for s, c, m in make_reader(fh).iter_messages(log_time_order=False)]


def _pose_matrix(rng: np.random.Generator) -> np.ndarray:
    T = np.eye(4)
    a = rng.uniform(-math.pi, math.pi)
    T[:2, :2] = [[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]
    T[:3, 3] = rng.normal(size=3)
    return T


def _step(rng: np.random.Generator, k: int, extra: bool):
    """One step's inputs: the helper calls and the fixed messages with their values."""
    pos, vel = rng.normal(size=6).tolist(), rng.normal(size=6).tolist()
    x, y, th, v, w, yaw = rng.normal(size=6).tolist()
    T1, T2 = _pose_matrix(rng), _pose_matrix(rng)
    zeta, arm = rng.normal(size=6).tolist(), rng.normal(size=4).tolist()
    err, act, dist = rng.normal(size=3).tolist(), float(rng.uniform()), float(rng.uniform())
    flag = bool(k % 2)

    def helpers(log: RunLogger, t: float, into: list) -> None:
        log.joint_states(t, NAMES, pos, vel, into=into)
        log.odometry(t, topics.ODOM, [x, y, th], [v, w], into=into)
        log.transforms(t, [(*FRAMES[0], T1), (*FRAMES[1], T2)], into=into)
        log.float_array(t, topics.CMD_ZETA, zeta, into=into)
        log.float_array(t, topics.CMD_ARM, arm, into=into)
        log.pose(t, topics.EE_POSE, T2[:3, 3], yaw, into=into)
        log.flag(t, topics.PUMP_STATE, flag, into=into)
        if extra:
            log.tasks(t, ["ee position"], [err], [act], into=into)
            log.scalar(t, topics.OBSTACLE_DISTANCE, dist, into=into)

    messages = [joint_state_message(topics.JOINT_STATES, "", NAMES),
                odometry_message(topics.ODOM), tf_message(topics.TF, FRAMES),
                float_array_message(topics.CMD_ZETA, 6), float_array_message(topics.CMD_ARM, 4),
                pose_message(topics.EE_POSE), bool_message(topics.PUMP_STATE)]
    values = [(pos, vel), (pose_values(x, y, 0.0, th), (v, 0.0, 0.0, 0.0, 0.0, w)),
              (transform_values(T1.tolist()), transform_values(T2.tolist())), zeta, arm,
              pose_values(*T2[:3, 3].tolist(), yaw), flag]
    if extra:
        messages += [float_array_message(topics.task_error_topic("ee position"), 3, "error"),
                     float64_message(topics.task_activation_topic("ee position")),
                     float64_message(topics.OBSTACLE_DISTANCE)]
        values += [err, act, dist]
    return helpers, tuple(messages), values


def test_write_step_writes_the_records_of_the_typed_helpers(tmp_path: Path) -> None:
    rng_a, rng_b = np.random.default_rng(3), np.random.default_rng(3)
    with RunLogger(tmp_path / "a.mcap") as a, RunLogger(tmp_path / "b.mcap") as b:
        a.text(0.0, topics.MISSION_EVENTS, "start")
        b.text(0.0, topics.MISSION_EVENTS, "start")
        for k in range(40):
            t = 0.05 * k
            extra = 10 <= k < 30  # topics that appear, then stop: new layouts, new channels
            helpers, _, _ = _step(rng_a, k, extra)
            batch: list = []
            helpers(a, t, batch)
            a.write_batch(t, batch)
            _, messages, values = _step(rng_b, k, extra)
            b.write_step(t, messages, values)
    ra, rb = _records(tmp_path / "a.mcap"), _records(tmp_path / "b.mcap")
    assert len(ra) == 1 + 20 * 7 + 20 * 10
    assert ra == rb
    log = read_log(tmp_path / "b.mcap")
    assert log.complete and topics.OBSTACLE_DISTANCE in log.topics()


def test_write_step_refuses_a_topic_of_another_type_and_a_closed_logger(tmp_path: Path) -> None:
    log = RunLogger(tmp_path / "c.mcap")
    log.scalar(0.0, "/x", 1.0)
    with pytest.raises(ValueError, match="/x already carries std_msgs/Float64"):
        log.write_step(0.1, (bool_message("/x"),), [True])
    log.close()
    with pytest.raises(RuntimeError, match="closed"):
        log.write_step(0.2, (float64_message("/x"),), [1.0])


def test_fixed_messages_are_cached() -> None:
    assert odometry_message(topics.ODOM) is odometry_message(topics.ODOM)
    assert float_array_message(topics.CMD_ZETA, 6) is not float_array_message(topics.CMD_ZETA, 5)


def test_a_topic_twice_in_a_step_and_bad_values_that_change_nothing(tmp_path: Path) -> None:
    x = float64_message("/x")
    with RunLogger(tmp_path / "a.mcap") as a, RunLogger(tmp_path / "b.mcap") as b:
        for k in range(3):
            t = 0.1 * k
            a.write_batch(t, [("/x", x.msg_type, x.encode(0, 0, v)) for v in (1.0 * k, 2.0)])
            b.write_step(t, (x, x), [1.0 * k, 2.0])  # k = 0: registers /x; then packed
            with pytest.raises(ValueError, match=r"do not fit the messages \['/x', '/x'\]"):
                b.write_step(t, (x, x), [1.0, "not a number"])
            with pytest.raises(ValueError, match=r"do not fit the messages \['/p'\]"):
                b.write_step(t, (pose_message("/p"),), [(0.0,) * 6])  # a value short
    ra = _records(tmp_path / "a.mcap")
    rb = _records(tmp_path / "b.mcap")
    assert [r[4] for r in ra] == [0, 1, 2, 3, 4, 5] and ra == rb  # nothing else written
