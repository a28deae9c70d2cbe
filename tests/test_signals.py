"""Signals sent to real ``taskprio mission`` processes: SIGTERM, a double Ctrl-C, Ctrl-C during
start-up and SIGKILL; the results are read with ``mcap``'s indexed reader and rosbags."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from taskprio.logging import topics

rosbag2 = pytest.importorskip("rosbags.rosbag2")
typesys = pytest.importorskip("rosbags.typesys")

#: A D* mission that never ends by itself: the target is out of reach, timeouts are long.
LONG_SCENARIO = """\
[mission]
name = "D*"
timeout_s = 100000
[controller]
subtask_timeout_s = 100000
[targets]
locations = [[0.5, 0.0, -2.0]]
"""


def _start(tmp_path: Path, sim: str = "kinematic") -> tuple[subprocess.Popen, Path]:
    scenario = tmp_path / "long.toml"
    scenario.write_text(LONG_SCENARIO)
    run_dir = tmp_path / "run"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "taskprio.cli", "mission", "D*", "--scenario", str(scenario),
         "--sim", sim, "--out", str(run_dir)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    return proc, run_dir


def _handlers_installed(pid: int) -> bool:
    """Whether the process catches SIGTERM (taskprio's guard is installed)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    for line in status.splitlines():
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) & (1 << (signal.SIGTERM - 1)))
    return False


def _wait_for_handlers(proc: subprocess.Popen, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while not _handlers_installed(proc.pid):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the guard was never installed"
        time.sleep(0.002)


def _wait_until_running(proc: subprocess.Popen, timeout: float = 60.0) -> None:
    """Until the progress display says the mission loop started."""
    deadline = time.monotonic() + timeout
    assert proc.stdout is not None
    for line in proc.stdout:
        if "log in" in line:
            return
        assert time.monotonic() < deadline
    pytest.fail(f"the mission never started: {proc.communicate()}")


def _finish(proc: subprocess.Popen, timeout: float = 60.0) -> tuple[int, str, str]:
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


def _read_with_mcap(path: Path) -> list[tuple[str, object]]:
    """Every message through the indexed reader (it needs the summary and footer)."""
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        messages = [(channel.topic, msg) for _, channel, _, msg in
                    reader.iter_decoded_messages()]
        assert len(messages) == summary.statistics.message_count
    return messages


def _read_with_rosbags(path: Path) -> int:
    store = typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)
    count = 0
    with rosbag2.Reader(path) as reader:
        for connection, _t, raw in reader.messages():
            store.deserialize_cdr(raw, connection.msgtype)
            count += 1
        assert count == reader.message_count
    return count


def _check_complete_run(run_dir: Path, signal_name: str) -> dict:
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["success"] is False
    assert summary["interrupted_by"] == signal_name
    messages = _read_with_mcap(run_dir / "run.mcap")
    assert len(messages) > 100
    assert _read_with_rosbags(run_dir / "run.mcap") == len(messages)
    # The robot was halted: the last logged wheel and arm commands are zero.
    for topic in (topics.CMD_WHEELS, topics.CMD_ARM):
        last = [m for t, m in messages if t == topic][-1]
        assert list(last.data) == [0.0] * len(last.data), topic
    return summary


def test_sigterm_halts_the_robot_and_completes_log_and_summary(tmp_path):
    proc, run_dir = _start(tmp_path)
    _wait_until_running(proc)
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    code, _, err = _finish(proc)
    assert code == 143, err
    assert "Traceback" not in err
    assert "stopped by SIGTERM" in err and "complete" in err
    summary = _check_complete_run(run_dir, "SIGTERM")
    assert summary["failure_reason"] == "stopped by SIGTERM"
    assert summary["sim_time_s"] > 0


def test_double_ctrl_c_still_leaves_a_complete_log_and_summary(tmp_path):
    proc, run_dir = _start(tmp_path)
    _wait_until_running(proc)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    time.sleep(0.01)
    proc.send_signal(signal.SIGINT)
    code, _, err = _finish(proc)
    assert code == 130, err
    assert "Traceback" not in err
    summary = _check_complete_run(run_dir, "SIGINT")
    assert "Ctrl-C" in summary["failure_reason"]


def test_ctrl_c_during_start_up_leaves_a_run_folder_with_a_summary(tmp_path):
    proc, run_dir = _start(tmp_path, sim="mujoco")
    _wait_for_handlers(proc)  # Python's own start-up is over; taskprio's is not
    proc.send_signal(signal.SIGINT)
    code, out, err = _finish(proc)
    assert code == 130, err
    assert "Traceback" not in err and "Traceback" not in out
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["success"] is False and summary["interrupted_by"] == "SIGINT"
    assert "during start-up" in summary["failure_reason"]


def test_sigkill_leaves_a_log_readers_open_up_to_about_the_last_second(tmp_path):
    proc, run_dir = _start(tmp_path)
    _wait_until_running(proc)
    time.sleep(2.5)
    killed_at = time.time()
    proc.send_signal(signal.SIGKILL)
    code, _, _ = _finish(proc)
    assert code == -signal.SIGKILL
    log = run_dir / "run.mcap"
    # The last chunk was written at most about a second before the kill.
    assert killed_at - log.stat().st_mtime < 2.5  # about 1 s, more on a busy machine
    messages = _read_with_mcap(log)
    assert len(messages) > 100
    assert _read_with_rosbags(log) == len(messages)
    assert not (run_dir / "summary.json").exists()
    # taskprio repair writes the summary that the killed run could not.
    result = subprocess.run([sys.executable, "-m", "taskprio.cli", "repair", str(run_dir)],
                            capture_output=True, text=True, check=False, timeout=60)
    assert result.returncode == 0, result.stderr
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["killed"] is True and summary["success"] is False
    assert summary["mission"] == "D*" and summary["sim_time_s"] > 0
    assert summary["log_messages"] == len(messages)
