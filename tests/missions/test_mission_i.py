"""Mission I (integration) end to end: it always ends with a named outcome and its figures
are in the summary on success and failure; on both shipped layouts, in the kinematic
simulator and in MuJoCo (slow), it succeeds and meets the issue's targets, judged by the
ground truth (every object within 3 cm of its place, none pushed, the footprint clear of
the walls, SLAM far better than dead reckoning)."""

from __future__ import annotations

import pytest

from taskprio.missions import load_scenario, run_mission

FIGURES = {"objects_total", "objects_placed", "placed_error_m", "explored_fraction", "map_f1",
           "slam_ate_m", "dead_reckoning_ate_m", "distance_travelled_m",
           "min_wall_clearance_m"}


def test_wall_clock_budget_ends_the_run_with_a_named_reason(tmp_path):
    path = tmp_path / "i.toml"
    text = load_scenario(mission="I").source.read_text()
    path.write_text(text.replace("[targets]\n", "[targets]\nwall_timeout_s = 3\n", 1))
    # The one mission I run that draws the report's three plots (a short log with every
    # topic of mission I: lidar, map, paths); the slow runs below skip them (--no-plots).
    result = run_mission(load_scenario(path), sim="kinematic", out_dir=tmp_path / "run",
                         quiet=True, make_plots=True)
    s = result.summary
    assert not s["success"]
    assert "wall-clock" in s["failure_reason"]
    assert s["wall_time_s"] < 60
    assert set(s) >= FIGURES - {"placed_error_m"}  # the figures are written on failure too
    assert s["objects_total"] == 3 and s["objects_placed"] == 0
    assert sum(s["time_breakdown_s"].values()) == pytest.approx(s["sim_time_s"], abs=0.5)
    for name in ("map.png", "errors.png", "velocities.png", "xy_path.png"):
        assert (result.run_dir / name).stat().st_size > 0, name
    # Mission I's own MCAP topics, decoded with their ROS 2 schemas.
    from taskprio.logging import topics
    from taskprio.logging.mcap_log import read_messages

    wanted = {topics.SLAM_MAP, topics.SLAM_POSE, topics.SLAM_PATH, topics.LIDAR,
              topics.PLANNED_PATH}
    msgs = read_messages(result.run_dir / "run.mcap", wanted)
    assert {m.topic for m in msgs} == wanted
    grid = [m.message for m in msgs if m.topic == topics.SLAM_MAP][-1]
    assert grid.info.width * grid.info.height == len(grid.data) > 1000
    assert grid.info.resolution == pytest.approx(0.05)
    values = set(grid.data)
    assert -1 in values and values <= set(range(-1, 101))
    plan = [m.message for m in msgs if m.topic == topics.PLANNED_PATH][-1]
    assert len(plan.poses) >= 2
    scan = [m.message for m in msgs if m.topic == topics.LIDAR][-1]
    assert len(scan.ranges) == 360


ROOMS = "task_i_rooms.toml"


def assert_targets(s: dict) -> None:
    """The issue's targets for mission I, judged by the ground truth."""
    assert s["success"], s["failure_reason"]
    assert set(s) >= FIGURES
    assert s["objects_total"] == 3 and s["objects_placed"] == 3
    errors = s["placed_error_m"]
    assert len(errors) == 3 and max(errors.values()) <= 0.03, errors
    assert s["explored_fraction"] >= 0.95
    assert s["map_f1"] >= 0.9
    # SLAM does real work: dead reckoning alone drifts by more than 10 cm.
    assert s["dead_reckoning_ate_m"] >= 0.1
    assert s["slam_ate_m"] <= 0.05 and s["slam_ate_m"] <= s["dead_reckoning_ate_m"] / 3
    # The whole footprint (body and platform) keeps a margin from the walls all run (the
    # DWA keeps 5 cm, 3 cm on a retry after getting stuck; lidar noise takes a little).
    assert s["min_wall_clearance_m"] > 0.015
    # Nothing was pushed while not carried: placed boxes and the distractor are obstacles.
    pushed = {k: o["pushed_m"] for k, o in s["objects"].items()}
    assert max(pushed.values()) <= s["push_tolerance_m"], pushed
    # Where the time went: every simulated second booked to a phase.
    phases = s["time_breakdown_s"]
    assert sum(phases.values()) == pytest.approx(s["sim_time_s"], abs=0.5), phases
    assert {"explore_frontiers", "navigate_to_pick", "navigate_to_place", "pick",
            "place"} <= set(phases)
    assert set(s["wall_breakdown_s"]) <= set(phases)


def _run_in_a_fresh_process(out, layout: str | None, sim: str) -> dict:
    """``taskprio mission I`` in a process of its own, exactly as a user runs it (the
    planner seeds OMPL per plan, so the run is the same inside a test session, but the
    command line is what users run). ``--no-plots``: the report's three
    plots are not what these runs check (drawn once, above); map.png is still drawn."""
    import json
    import subprocess
    import sys
    from importlib import resources

    cmd = [sys.executable, "-m", "taskprio.cli", "mission", "I", "--sim", sim,
           "--out", str(out), "--quiet", "--no-plots"]
    if layout is not None:
        cmd += ["--scenario", str(resources.files("taskprio.missions") / "scenarios" / layout)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode in (0, 1), done.stderr[-2000:]  # success or a named failure
    return json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("mission_i") / "run"
    return out, _run_in_a_fresh_process(out, None, "kinematic")


@pytest.mark.slow
def test_mission_i_succeeds(default_run):
    run_dir, s = default_run
    assert_targets(s)
    assert s["objects_found"] == [1, 2, 3]  # the distractor (id 9) is never fetched
    assert set(s.get("ignored_marker_ids", [])) <= {9}
    # Re-localised before every place.
    assert set(s["relocalised_m"]) == {"1", "2", "3"}
    # ... and again right before moving down, by no more than a matched correction.
    last = s["relocalised_before_down_m"]
    assert set(last) == {"1", "2", "3"} and max(last.values()) <= 0.15, last
    assert (run_dir / "map.png").stat().st_size > 0


@pytest.mark.slow
def test_mission_i_on_the_rooms_layout(tmp_path):
    s = _run_in_a_fresh_process(tmp_path / "run", ROOMS, "kinematic")
    assert_targets(s)
    assert s["objects_found"] == [4, 5, 6]


@pytest.mark.slow
@pytest.mark.parametrize("layout", [None, ROOMS], ids=["default", "rooms"])
def test_mission_i_succeeds_in_mujoco(tmp_path, layout):
    pytest.importorskip("taskprio.sim.mujoco")
    s = _run_in_a_fresh_process(tmp_path / "run", layout, "mujoco")
    assert s["simulator"] == "mujoco"
    assert_targets(s)
