"""The end-of-run lines that ``taskprio mission`` and ``taskprio ros mission`` print."""

from __future__ import annotations

from pathlib import Path

import pytest

from taskprio.missions.reporting import print_outcome

RUN = Path("runs/G-1")


def test_a_simulated_success_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    print_outcome({"success": True, "mission": "G", "sim_time_s": 57.43,
                   "wall_time_s": 0.349, "failure_reason": ""}, RUN)
    assert capsys.readouterr().out == (
        "SUCCESS: mission G in 57.4 s simulated (0.3 s wall); run folder runs/G-1\n")


def test_a_failure_names_its_reason(capsys: pytest.CaptureFixture[str]) -> None:
    print_outcome({"success": False, "mission": "E", "sim_time_s": 3.0, "wall_time_s": 1.25,
                   "failure_reason": "GoToLocation 1: timed out"}, RUN)
    assert capsys.readouterr().out.splitlines() == [
        "FAILURE: mission E in 3.0 s simulated (1.2 s wall); run folder runs/G-1",
        "reason: GoToLocation 1: timed out"]


def test_a_run_over_ros_adds_the_loop_timing(capsys: pytest.CaptureFixture[str]) -> None:
    summary = {"success": True, "mission": "G", "sim_time_s": 60.04, "wall_time_s": 61.2,
               "failure_reason": "", "ros": {"timing": {"rate_hz": 49.96,
                                                         "jitter_ms_p99": 1.234}}}
    print_outcome(summary, RUN)
    assert capsys.readouterr().out == (
        "SUCCESS: mission G over ROS in 60.0 s (61.2 s wall); loop 50.0 Hz, p99 jitter "
        "1.23 ms; run folder runs/G-1\n")
    summary["ros"] = {}  # no timing measured (the run stopped before its first tick)
    print_outcome(summary, RUN)
    assert "loop nan Hz, p99 jitter nan ms" in capsys.readouterr().out
