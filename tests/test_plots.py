"""taskprio.plots: read_run from synthetic logs and the three report figures."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from taskprio.logging import RunLogger, topics
from taskprio.plots import RunData, plot_run, read_run
from taskprio.robots.params import SWIFTPRO

N = 60
DT = 0.1


def _write_run(
    path: Path,
    *,
    arm_only: bool = False,
    ground_truth: bool = True,
    obstacle: bool = True,
    limits: bool = True,
) -> Path:
    with RunLogger(path) as log:
        log.metadata("mission", {"name": "synthetic"})
        if limits:
            log.joint_limits([-1.0, -1.2, -1.3, -1.4], [1.0, 0.04, 0.03, 1.4])
        for k in range(N):
            t = k * DT
            q = [0.5 * math.sin(t), -0.3 - 0.01 * k, -0.2, 0.1 * t]
            log.joint_states(t, [*topics.ARM_JOINTS, *topics.WHEEL_JOINTS], [*q, t, 2 * t])
            base = [0.1 * t, 0.05 * t, 0.02 * t]
            if not arm_only:
                log.odometry(t, topics.ODOM, [base[0] + 0.01, base[1], base[2]], [0.1, 0.02])
                if ground_truth:
                    log.odometry(t, topics.ODOM_GROUND_TRUTH, base, [0.1, 0.02])
                log.float_array(t, topics.CMD_ZETA, [0.1, 0.02, *np.cos(t + np.arange(4))])
            else:
                log.float_array(t, topics.CMD_ARM_DQ, np.cos(t + np.arange(4)))
            log.pose(t, topics.EE_POSE, [base[0] + 0.3, base[1] - 0.05 * math.sin(t), -0.2])
            log.scalar(t, topics.EE_ERROR_NORM, math.exp(-t))
            if obstacle:
                log.scalar(t, topics.OBSTACLE_DISTANCE, 1.0 - 0.01 * k)
    return log.path


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("run_full")
    _write_run(d)
    return d


def test_read_run_arrays(run_dir: Path) -> None:
    run = read_run(run_dir)
    assert isinstance(run, RunData) and run.complete
    assert run.path == run_dir / "run.mcap"
    assert run.q_arm.shape == (N, 4) and run.t_joints.shape == (N,)
    np.testing.assert_allclose(run.t_joints, np.arange(N) * DT, atol=1e-9)
    np.testing.assert_allclose(run.q_arm[:, 0], 0.5 * np.sin(run.t_joints))
    np.testing.assert_allclose(run.q_lower, [-1.0, -1.2, -1.3, -1.4])
    np.testing.assert_allclose(run.q_upper, [1.0, 0.04, 0.03, 1.4])
    np.testing.assert_allclose(run.ee_error_norm, np.exp(-run.t_ee_error))
    assert run.zeta.shape == (N, 6) and run.zeta_topic == topics.CMD_ZETA
    assert not run.is_arm_only
    assert run.base_topic == topics.ODOM_GROUND_TRUTH
    np.testing.assert_allclose(run.base_xy[:, 0], 0.1 * run.t_base)  # ground truth, not odom
    assert run.ee_xy.shape == (N, 2)
    assert run.obstacle_distance is not None and run.obstacle_distance.shape == (N,)


def test_plot_run_creates_three_pngs(run_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "plots"
    paths = plot_run(read_run(run_dir), out)
    assert [p.name for p in paths] == ["errors.png", "velocities.png", "xy_path.png"]
    for p in paths:
        assert p.parent == out
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        assert len(data) > 15_000, p


def test_plot_run_accepts_a_path(run_dir: Path, tmp_path: Path) -> None:
    paths = plot_run(run_dir / "run.mcap", tmp_path)
    assert all(p.is_file() for p in paths)


def test_arm_only_run_without_odometry(tmp_path: Path) -> None:
    _write_run(tmp_path, arm_only=True, obstacle=False, limits=False)
    run = read_run(tmp_path / "run.mcap")
    assert run.is_arm_only and run.zeta.shape == (N, 4)
    assert run.zeta_topic == topics.CMD_ARM_DQ
    assert run.base_xy.shape == (0, 2) and run.base_topic == ""
    assert run.obstacle_distance is None
    np.testing.assert_allclose(run.q_lower, SWIFTPRO.lower_limits)  # fallback to params
    np.testing.assert_allclose(run.q_upper, SWIFTPRO.upper_limits)
    paths = plot_run(run, tmp_path / "plots")
    assert all(p.stat().st_size > 10_000 for p in paths)


def test_dead_reckoning_fallback(tmp_path: Path) -> None:
    _write_run(tmp_path, ground_truth=False)
    run = read_run(tmp_path)
    assert run.base_topic == topics.ODOM
    np.testing.assert_allclose(run.base_xy[:, 0], 0.1 * run.t_base + 0.01)


def test_truncated_log_still_plots(run_dir: Path, tmp_path: Path) -> None:
    data = (run_dir / "run.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.8)])
    run = read_run(cut)
    assert not run.complete
    assert len(run.t_joints) > 0
    assert len(plot_run(run, tmp_path / "p")) == 3


def test_missing_paths(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="no_such_dir"):
        read_run(tmp_path / "no_such_dir")
    with pytest.raises(FileNotFoundError, match="ghost"):
        read_run(tmp_path / "ghost.mcap")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="empty"):
        read_run(tmp_path / "empty")


def test_missing_topics_are_named(tmp_path: Path) -> None:
    with RunLogger(tmp_path) as log:
        log.scalar(0.0, topics.EE_ERROR_NORM, 1.0)
    with pytest.raises(ValueError) as exc:
        read_run(tmp_path)
    msg = str(exc.value)
    assert topics.JOINT_STATES in msg and topics.EE_POSE in msg and topics.CMD_ZETA in msg
    assert topics.EE_ERROR_NORM not in msg.split("topics:")[1]


def test_joint_states_without_arm_joints(tmp_path: Path) -> None:
    with RunLogger(tmp_path) as log:
        log.joint_states(0.0, list(topics.WHEEL_JOINTS), [0.0, 0.0])
        log.scalar(0.0, topics.EE_ERROR_NORM, 1.0)
        log.pose(0.0, topics.EE_POSE, [0, 0, 0])
        log.float_array(0.0, topics.CMD_ZETA, np.zeros(6))
    with pytest.raises(ValueError, match="swiftpro/joint1"):
        read_run(tmp_path)


def test_wrong_zeta_width(tmp_path: Path) -> None:
    with RunLogger(tmp_path) as log:
        log.joint_states(0.0, list(topics.ARM_JOINTS), np.zeros(4))
        log.scalar(0.0, topics.EE_ERROR_NORM, 1.0)
        log.pose(0.0, topics.EE_POSE, [0, 0, 0])
        log.float_array(0.0, topics.CMD_ZETA, np.zeros(4))
    with pytest.raises(ValueError, match="expected 6 values"):
        read_run(tmp_path)
