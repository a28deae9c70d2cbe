"""The command line: exit statuses, run folders, plots, scenarios, benchmark."""

from __future__ import annotations

import itertools
import json
import random
import subprocess
import sys
import time
from pathlib import Path

import pytest

from taskprio.benchmark import main as bench_main
from taskprio.cli import main
from taskprio.missions import ScenarioError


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


def test_no_plots_then_plot_redraws_from_the_log(tmp_path, capsys):
    run = tmp_path / "g"
    assert main(["mission", "G", "--sim", "kinematic", "--out", str(run), "--quiet",
                 "--no-plots"]) == 0
    assert list(run.glob("*.png")) == []  # --no-plots: the log and summary, no figures
    assert json.loads((run / "summary.json").read_text())["success"]
    assert main(["plot", str(run)]) == 0
    assert sorted(p.name for p in run.glob("*.png")) == ["errors.png", "velocities.png",
                                                         "xy_path.png"]


def test_scenario_prints_a_template(capsys):
    assert main(["scenario", "G"]) == 0
    assert 'name = "G"' in capsys.readouterr().out


def test_shipped_scenarios_by_name(tmp_path, monkeypatch, capsys):
    """A shipped scenario is printed and loaded by its name; a file of that name in the
    working folder wins; an unknown name lists the shipped ones."""
    from taskprio.missions import load_scenario

    assert main(["scenario", "task_i_rooms"]) == 0
    assert 'name = "I"' in capsys.readouterr().out
    rooms = load_scenario("task_i_rooms")
    assert rooms.name == "I" and rooms.source.name == "task_i_rooms.toml"
    assert load_scenario("task_i_rooms.toml").source == rooms.source
    monkeypatch.chdir(tmp_path)
    (tmp_path / "task_i_rooms.toml").write_text("not toml [")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario("task_i_rooms.toml")
    assert main(["scenario", "nonesuch"]) == 2
    assert "task_i_rooms" in capsys.readouterr().err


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


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


E_SCENARIO = ('[mission]\nname = "E"\n[[boxes]]\nname = "b"\nposition = [0.3, 0]\n'
              '[targets]\nobject = "b"\n')


@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        ('[mission]\nname = "E"\n'.encode("utf-16"), "UTF-16"),
        (b"# \xe9t\xe9\n" + E_SCENARIO.encode(), "not UTF-8 text: byte 0xe9"),
        (random.Random(1).randbytes(2000), "not UTF-8"),
        (E_SCENARIO.replace("[targets]", '[[boxes]]\nname = "b"\nposition = [1, 1]\n[targets]')
         .encode(), "boxes[1].name = 'b'"),
        (E_SCENARIO.replace("[targets]", "[controller]\ncontrol_rate_hz = 1e9\n[targets]")
         .encode(), "controller.control_rate_hz"),
    ],
)
def test_bad_scenarios_give_one_line_and_exit_2(tmp_path, capsys, data, fragment):
    path = tmp_path / "bad.toml"
    path.write_bytes(data)
    for argv in (["mission", "E", "--scenario", str(path), "--sim", "kinematic"],
                 ["mjcf", "--scenario", str(path), "--out", str(tmp_path / "m")]):
        assert main(argv) == 2
        line = _one_line_error(capsys)
        assert line.startswith("taskprio: error: ") and fragment in line, line


def test_a_huge_value_prints_one_short_line_quickly(tmp_path, capsys):
    numbers = ", ".join(["0.25"] * 150_000)
    path = tmp_path / "huge.toml"
    path.write_text(f'[mission]\nname = "D*"\n[targets]\nlocations = [[{numbers}]]\n')
    t0 = time.monotonic()
    assert main(["mission", "D*", "--scenario", str(path), "--sim", "kinematic"]) == 2
    assert time.monotonic() - t0 < 10  # was half a minute for 50 MB: no formatting of it all
    line = _one_line_error(capsys)
    assert len(line) < 400 and "targets.locations[0]" in line


def _unwritable_paths(tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    return {"under /proc": Path("/proc/taskprio-test/run"), "an existing file": a_file,
            "under a file": a_file / "run"}


@pytest.mark.parametrize("case", ["under /proc", "an existing file", "under a file"])
def test_an_out_that_cannot_be_written_gives_one_line_and_exit_2(tmp_path, capsys, case):
    out = _unwritable_paths(tmp_path)[case]
    assert main(["mission", "E", "--sim", "kinematic", "--quiet", "--out", str(out)]) == 2
    line = _one_line_error(capsys)
    assert line.startswith("taskprio: error: --out: ") and str(out) in line
    assert main(["mjcf", "E", "--out", str(out)]) == 2
    line = _one_line_error(capsys)
    assert line.startswith("taskprio: error: --out: ") and str(out) in line


@pytest.mark.parametrize("case", ["under /proc", "a directory", "under a file"])
def test_bench_json_that_cannot_be_written_gives_one_line_and_exit_2(tmp_path, capsys, case):
    path = {"under /proc": Path("/proc/taskprio-bench.json"), "a directory": tmp_path,
            "under a file": _unwritable_paths(tmp_path)["under a file"]}[case]
    t0 = time.monotonic()
    assert main(["bench", "--json", str(path)]) == 2
    assert time.monotonic() - t0 < 5  # checked before the benchmark runs
    line = _one_line_error(capsys)
    assert line.startswith("taskprio: error: --json: ") and str(path) in line


@pytest.mark.parametrize(
    ("argv", "hint"),
    [
        (["mission"], "try 'taskprio mission --help'"),
        (["mission", "E", "--sim", "gazebo"], "try 'taskprio mission --help'"),
        (["mission", "E", "--bogus"], "try 'taskprio mission --help'"),
        (["plot"], "try 'taskprio plot --help'"),
        (["fly"], "try 'taskprio --help'"),
        ([], "try 'taskprio --help'"),
    ],
)
def test_usage_errors_are_one_line_with_a_hint(capsys, argv, hint):
    assert main(argv) == 2
    line = _one_line_error(capsys)
    assert "error: " in line and line.endswith(hint), line
    assert "usage:" not in line


def test_repair_command(tmp_path, capsys):
    from taskprio.logging import RunLogger, topics

    run = tmp_path / "run"
    with RunLogger(run) as log:
        log.metadata("mission", {"name": "G"})
        for k in range(300):
            log.scalar(k * 0.05, topics.EE_ERROR_NORM, float(k))
    data = (run / "run.mcap").read_bytes()
    (run / "run.mcap").write_bytes(data[: len(data) * 2 // 3])
    assert main(["repair", str(run)]) == 0
    out = capsys.readouterr().out
    assert "rewritten as a complete MCAP" in out and "summary.json: written" in out
    assert json.loads((run / "summary.json").read_text())["killed"] is True
    assert main(["repair", str(run / "run.mcap")]) == 0
    assert "already complete" in capsys.readouterr().out
    assert main(["repair", str(tmp_path / "nothing")]) == 2
    assert "no MCAP log" in _one_line_error(capsys)


def test_log_rates_from_the_command_line(tmp_path, capsys):
    from taskprio.logging import read_log, topics

    out = tmp_path / "e"
    assert main(["mission", "E", "--sim", "kinematic", "--out", str(out), "--quiet",
                 "--log-rate", "5", "--camera-rate", "0"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    states = read_log(out, topics=[topics.JOINT_STATES]).messages
    # every 10th tick of the 50 Hz control, plus the final state
    assert abs(len(states) - (summary["sim_time_s"] * 5 + 2)) <= 2
    assert min(b.t - a.t for a, b in itertools.pairwise(states[:-1])) >= 0.2 - 1e-9
    for bad in (["--log-rate", "0"], ["--camera-rate", "-1"], ["--log-rate", "nan"]):
        assert main(["mission", "E", "--sim", "kinematic", "--out", str(out), *bad]) == 2
        assert "--log-rate/--camera-rate" in capsys.readouterr().err
