"""Honest outcomes: ground-truth judging of where the objects end (issue 11)."""

from __future__ import annotations

import numpy as np

from taskprio.missions import load_scenario, run_mission
from taskprio.missions.outcome import ObjectMonitor, PlacedTarget
from taskprio.robots.params import TURTLEBOT
from taskprio.sim import Box, World
from taskprio.sim.kinematic import KinematicSim


def _world(*boxes):
    return World(boxes=tuple(Box.on_floor(n, x, y, size=(0.1, 0.1, 0.12)) for n, x, y in boxes))


def test_kinematic_base_pushes_a_box_it_drives_into_and_the_monitor_sees_it():
    sim = KinematicSim(_world(("box", 0.5, 0.0), ("aside", 0.0, 1.0)))
    monitor = ObjectMonitor(sim, ["box", "aside"], TURTLEBOT)
    sim.command_base_velocity(0.2, 0.0)
    for _ in range(100):  # 2 s at 0.2 m/s: the body front reaches x = 0.577
        sim.advance(0.02)
        monitor.sample(sim.time)
    box = sim.object_position("box")
    assert abs(box[0] - (0.4 + 0.177 + 0.05)) < 0.01  # touching the body's front
    reason, entries = monitor.judge([], push_tolerance=0.01)
    assert "'box' was pushed" in reason and "aside" not in reason
    assert entries["objects"]["box"]["pushed_m"] > 0.1
    assert entries["objects"]["aside"]["pushed_m"] == 0.0


def test_turning_in_place_sweeps_a_box_beside_the_platform():
    # The platform's rear-left corner sweeps a circle of radius ~0.25 m: a box there is hit.
    sim = KinematicSim(_world(("box", -0.1, -0.27)))
    monitor = ObjectMonitor(sim, ["box"], TURTLEBOT)
    sim.command_base_velocity(0.0, 1.0)
    for _ in range(100):
        sim.advance(0.02)
        monitor.sample(sim.time)
    reason, _ = monitor.judge([], 0.01)
    assert "pushed" in reason


def test_placed_error_beyond_the_tolerance_fails_the_mission(tmp_path):
    sc = load_scenario(mission="G")
    targets = dict(sc.targets, place_tolerance=0.0005)
    from dataclasses import replace

    result = run_mission(replace(sc, targets=targets), sim="kinematic", out_dir=tmp_path / "g",
                         quiet=True, make_plots=False)
    s = result.summary
    assert not s["success"]
    assert "from its place target" in s["failure_reason"]
    assert s["objects"]["box"]["placed_error_m"] > 0.0005
    assert s["objects"]["box"]["place_tolerance_m"] == 0.0005


def test_summary_reports_every_object_final_pose_and_push(tmp_path):
    result = run_mission(load_scenario(mission="G"), sim="kinematic", out_dir=tmp_path / "g",
                         quiet=True, make_plots=False)
    s = result.summary
    assert s["success"], s["failure_reason"]
    obj = s["objects"]["box"]
    assert np.hypot(*(np.array(obj["final_position"][:2]) - [0.8, -0.9])) < 0.02
    assert obj["pushed_m"] <= 0.01 and "final_yaw" in obj
    assert s["push_tolerance_m"] == 0.01


def test_monitor_platform_target_follows_the_base():
    sim = KinematicSim(World(start_pose=(1.0, 2.0, np.pi / 2)))
    m = ObjectMonitor(sim, [], TURTLEBOT)
    xy = m.target_xy(PlacedTarget("b", (-0.17, 0.0), 0.02, "base"))
    assert np.allclose(xy, [1.0, 2.0 - 0.17])


def test_push_figures_equal_a_numpy_reference_over_moving_and_still_stretches():
    """The monitor's path length and largest displacement of a pushed box equal, bit for
    bit, the numpy figures of the box's sampled track, across ticks where it moves and
    where it stands still (pushed, then left, then pushed again)."""
    sim = KinematicSim(_world(("box", 0.5, 0.0)))
    monitor = ObjectMonitor(sim, ["box"], TURTLEBOT)
    track = [sim.object_position("box")[:2]]
    for v in [0.2] * 110 + [0.0] * 40 + [-0.1] * 30 + [0.2] * 60:
        sim.command_base_velocity(v, 0.0)
        sim.advance(0.02)
        monitor.sample(sim.time)
        track.append(sim.object_position("box")[:2])
    xy = np.array(track)
    steps = np.hypot(*(xy[1:] - xy[:-1]).T)
    assert (steps == 0.0).sum() > 50 and (steps > 0.0).sum() > 50  # both kinds of tick
    path = 0.0
    for s in steps.tolist():
        path += s
    tr = monitor.tracks["box"]
    assert tr.pushed_path == path
    assert tr.max_pushed == float(np.hypot(*(xy - xy[0]).T).max()) > 0.1
    assert tr.periods == [tr.max_pushed]
