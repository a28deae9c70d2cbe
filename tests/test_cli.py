"""The command line: exit statuses, run folders, plots, scenarios, benchmark."""

from __future__ import annotations

import json
import subprocess
import sys

from taskprio.benchmark import main as bench_main
from taskprio.cli import main


def test_mission_success_writes_a_run_folder(tmp_path, capsys):
    out = tmp_path / "e"
    assert main(["mission", "E", "--sim", "kinematic", "--out", str(out), "--quiet"]) == 0
    assert "SUCCESS: mission E" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["success"] and summary["mission"] == "E"
    for name in ("run.mcap", "errors.png", "velocities.png", "xy_path.png", "tree.txt"):
        assert (out / name).exists()


def test_progress_display_shows_subtasks(tmp_path, capsys):
    assert main(["mission", "E", "--sim", "kinematic", "--out", str(tmp_path / "e")]) == 0
    text = capsys.readouterr().out
    assert "Adjust_EE ..." in text and "Pick_Object: SUCCESS" in text


def test_mission_failure_exits_1_with_the_reason(tmp_path, capsys):
    scenario = tmp_path / "far.toml"
    scenario.write_text('[mission]\nname = "D*"\n[controller]\nsubtask_timeout_s = 5\n'
                        '[targets]\nlocations = [[0.5, 0.0, -2.0]]\n')
    code = main(["mission", "D*", "--scenario", str(scenario), "--sim", "kinematic",
                 "--out", str(tmp_path / "far"), "--quiet"])
    assert code == 1
    assert "reason: GoToLocation 1: timed out" in capsys.readouterr().out


def test_bad_input_exits_2(tmp_path, capsys):
    assert main(["mission", "Q", "--sim", "kinematic"]) == 2
    assert "unknown mission 'Q'" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text('[mission]\nname = "E"\n[controller]\ndamping = "lots"\n')
    assert main(["mission", "E", "--scenario", str(bad), "--sim", "kinematic"]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "controller.damping = 'lots'" in err
    assert main(["mission", "E", "--scenario", str(tmp_path / "missing.toml")]) == 2
    assert main(["plot", str(tmp_path / "no-such-run")]) == 2
    assert "no such run log" in capsys.readouterr().err
    assert main(["mission", "E", "--seed", "-3"]) == 2
    assert main(["mission"]) == 2  # argparse usage error


def test_plot_redraws_from_the_log(tmp_path, capsys):
    run = tmp_path / "g"
    assert main(["mission", "G", "--sim", "kinematic", "--out", str(run), "--quiet"]) == 0
    for png in run.glob("*.png"):
        png.unlink()
    assert main(["plot", str(run)]) == 0
    assert sorted(p.name for p in run.glob("*.png")) == ["errors.png", "velocities.png",
                                                         "xy_path.png"]


def test_scenario_prints_a_template(capsys):
    assert main(["scenario", "G"]) == 0
    assert 'name = "G"' in capsys.readouterr().out


def test_benchmark_writes_json(tmp_path, capsys):
    path = tmp_path / "bench.json"
    assert bench_main(["--repeat", "2", "--json", str(path)],
                      sections=("controller", "mink")) == 0
    figures = json.loads(path.read_text())
    assert {"step_us", "compiled_step_us", "textbook_us", "mink_step_us"} <= set(figures)
    assert figures["step_us"] > 0 and figures["textbook_us"] > 0
    assert figures["compiled_step_us"] > 0
    assert "compiled" in capsys.readouterr().out


def test_batch_benchmark_figures():
    from taskprio.benchmark import batch_figures

    figures = batch_figures(n=500, repeat=2)
    assert figures["batch_robot_steps_per_s"] > 0 and figures["batch_n"] == 500


def test_console_script_runs():
    result = subprocess.run([sys.executable, "-m", "taskprio.cli", "--help"],
                            capture_output=True, text=True, check=False)
    assert result.returncode == 0 and "mission" in result.stdout
