"""Every mission in the kinematic simulator, failure paths, logs and plots."""

from __future__ import annotations

import json

import numpy as np
import pytest

from taskprio.logging import read_log, topics
from taskprio.missions import load_scenario, run_mission
from taskprio.missions import runner as runner_module
from taskprio.plots import plot_run, read_run

REQUIRED = {"mission", "success", "failure_reason", "sim_time_s", "wall_time_s",
            "final_ee_error_m", "max_joint_limit_violation_rad", "subtasks"}


def run(mission, tmp_path, **kwargs):
    return run_mission(load_scenario(mission=mission), sim="kinematic",
                       out_dir=tmp_path / mission.replace("*", "star"), quiet=True, **kwargs)


@pytest.mark.parametrize("mission", ["D*", "E", "F", "G"])
def test_mission_succeeds_in_the_kinematic_simulator(mission, tmp_path):
    result = run(mission, tmp_path)
    s = result.summary
    assert s["success"], s["failure_reason"]
    assert set(s) >= REQUIRED
    assert s["failure_reason"] == ""
    assert s["final_ee_error_m"] < 0.01
    assert s["max_joint_limit_violation_rad"] <= 1e-3
    assert all(t["outcome"] == "SUCCESS" for t in s["subtasks"])
    for name in ("run.mcap", "summary.json", "errors.png", "velocities.png", "xy_path.png",
                 "tree.txt"):
        assert (result.run_dir / name).stat().st_size > 0, name
    assert json.loads((result.run_dir / "summary.json").read_text()) == s


def test_pick_missions_really_move_the_object(tmp_path):
    f = run("F", tmp_path)
    g = run("G", tmp_path)
    assert f.success and g.success
    assert g.summary["placed_error_m"] < 0.02  # perfect odometry in the kinematic simulator


def test_task_d_reaches_three_and_reports_the_fourth_honestly(tmp_path):
    s = run("D", tmp_path).summary
    outcomes = [t["outcome"] for t in s["subtasks"] if t["name"].startswith("GoToLocation")]
    if s["success"]:
        assert outcomes == ["SUCCESS"] * 4
    else:
        assert outcomes[:3] == ["SUCCESS"] * 3 and outcomes[3] == "FAILURE"
        assert "GoToLocation 4" in s["failure_reason"]
        assert "timed out" in s["failure_reason"]


def test_unreachable_target_fails_cleanly_within_its_timeout(tmp_path):
    path = tmp_path / "unreachable.toml"
    path.write_text('[mission]\nname = "D*"\n[controller]\nsubtask_timeout_s = 20\n'
                    '[targets]\nlocations = [[1.0, 0.0, -1.5]]\n')
    result = run_mission(load_scenario(path), sim="kinematic", out_dir=tmp_path / "u",
                         quiet=True)
    s = result.summary
    assert not s["success"]
    assert "GoToLocation 1: timed out after 20 s" in s["failure_reason"]
    assert s["sim_time_s"] < 20 + 10  # Adjust_EE plus the timeout, not the mission timeout
    assert s["subtasks"][-1]["outcome"] == "FAILURE"
    assert s["max_joint_limit_violation_rad"] <= 1e-3


def test_log_has_the_ros2_topics_and_plots_rebuild_from_it(tmp_path):
    result = run("G", tmp_path)
    log = read_log(result.run_dir / "run.mcap")
    assert log.complete
    for topic in (topics.JOINT_STATES, topics.ODOM, topics.ODOM_GROUND_TRUTH, topics.TF,
                  topics.CMD_ZETA, topics.CMD_WHEELS, topics.CMD_ARM, topics.EE_POSE,
                  topics.EE_TARGET, topics.EE_ERROR_NORM, topics.PUMP_STATE,
                  topics.MISSION_STATUS):
        assert topic in log.topics(), topic
    assert any(t.startswith(topics.TASKS_PREFIX) for t in log.topics())
    statuses = [m.message.data for m in log.messages if m.topic == topics.MISSION_STATUS]
    assert "Pick_Object: RUNNING" in statuses and "Task G: SUCCESS" in statuses
    for png in result.run_dir.glob("*.png"):
        png.unlink()
    out = tmp_path / "replot"
    paths = plot_run(result.run_dir, out)
    assert sorted(p.name for p in paths) == ["errors.png", "velocities.png", "xy_path.png"]
    data = read_run(result.run_dir)
    assert data.zeta.shape[1] == 6
    assert np.max(np.abs(data.zeta[:, 0])) <= 0.5 + 1e-9  # velocity scaling of v


def test_ctrl_c_mid_run_leaves_a_readable_log(tmp_path, monkeypatch):
    real_make_sim = runner_module.make_sim

    def make_interrupting_sim(kind, world):
        sim = real_make_sim(kind, world)
        advance = sim.advance

        def advance_then_interrupt(dt):
            advance(dt)
            if sim.time > 3.0:
                raise KeyboardInterrupt

        sim.advance = advance_then_interrupt
        return sim

    monkeypatch.setattr(runner_module, "make_sim", make_interrupting_sim)
    with pytest.raises(KeyboardInterrupt):
        run("G", tmp_path)
    run_dir = tmp_path / "G"
    log = read_log(run_dir / "run.mcap")
    assert log.complete and len(log.messages) > 100
    summary = json.loads((run_dir / "summary.json").read_text())
    assert not summary["success"] and "Ctrl-C" in summary["failure_reason"]
    assert (run_dir / "errors.png").exists()


def test_task_h_without_a_camera_fails_with_the_reason(tmp_path):
    s = run("H", tmp_path).summary
    assert not s["success"]
    assert "no camera" in s["failure_reason"]


def test_an_error_mid_run_still_leaves_a_complete_log_and_summary(tmp_path, monkeypatch):
    real_make_sim = runner_module.make_sim

    def make_failing_sim(kind, world):
        sim = real_make_sim(kind, world)
        advance = sim.advance

        def advance_then_fail(dt):
            advance(dt)
            if sim.time > 2.0:
                raise RuntimeError("wheel driver lost")

        sim.advance = advance_then_fail
        return sim

    monkeypatch.setattr(runner_module, "make_sim", make_failing_sim)
    with pytest.raises(RuntimeError, match="wheel driver lost"):
        run("G", tmp_path)
    run_dir = tmp_path / "G"
    log = read_log(run_dir / "run.mcap")
    assert log.complete and len(log.messages) > 100
    summary = json.loads((run_dir / "summary.json").read_text())
    assert not summary["success"]
    assert summary["failure_reason"] == ("the run stopped on an error: RuntimeError: "
                                         "wheel driver lost")
