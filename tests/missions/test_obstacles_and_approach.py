"""Objects are obstacles, approach sides, task D everywhere (issue 11; kinematic simulator:
its base pushes boxes it overlaps, so a mission that touches one fails honestly)."""

from __future__ import annotations

import io
import math

import numpy as np
import py_trees
import pytest

from taskprio.missions import load_scenario, run_mission
from taskprio.missions.context import MissionContext
from taskprio.missions.navigate import DriveBase, approach_pose, configuration_base_pose
from taskprio.missions.outcome import ObjectMonitor
from taskprio.robots.params import TURTLEBOT
from taskprio.sim import Box, World
from taskprio.sim.kinematic import KinematicSim

BOX = 'size = [0.10, 0.10, 0.12]\nmarker_id = 3\nmarker_size = 0.075\n'


def g_scenario(tmp_path, obj, place, start=(0.0, 0.0, 0.0), extra="", targets=""):
    text = (f'[mission]\nname = "G"\n[robot]\nstart_pose = {list(start)}\n'
            f'[controller]\nmax_velocity = [0.3, 0.6, 1.0, 1.0, 1.0, 1.0]\n'
            f'[[boxes]]\nname = "box"\nposition = {list(obj)}\n{BOX}{extra}'
            f'[targets]\nobject = "box"\nplace = {list(place)}\n{targets}')
    path = tmp_path / "g.toml"
    path.write_text(text)
    return load_scenario(path, mission="G")


def run(scenario, tmp_path):
    out = io.StringIO()
    result = run_mission(scenario, sim="kinematic", out_dir=tmp_path / "run", out=out,
                         make_plots=False)
    return result.summary, out.getvalue()


def test_object_on_the_robots_far_side_is_approached_from_the_robot(tmp_path):
    s, _ = run(g_scenario(tmp_path, (-1.3, 0.4), (0.4, 1.2)), tmp_path)
    assert s["success"], s["failure_reason"]
    assert s["objects"]["box"]["pushed_m"] <= 0.01
    assert s["objects"]["box"]["placed_error_m"] <= 0.02


def test_an_object_on_the_way_back_to_the_start_is_driven_around(tmp_path):
    extra = '[[boxes]]\nname = "crate"\nposition = [0.45, -0.27]\n' + BOX.replace("3", "4", 1)
    s, text = run(g_scenario(tmp_path, (1.5, 0.4), (1.4, -0.7), extra=extra), tmp_path)
    assert s["success"], s["failure_reason"]
    assert s["objects"]["crate"]["pushed_m"] == 0.0
    assert "Drive back to start: detour via" in text


def test_no_way_to_the_object_fails_with_that_reason(tmp_path):
    # Four boxes wall in the start: the base cannot leave without pushing one.
    extra = "".join(f'[[boxes]]\nname = "w{k}"\nposition = [{x}, {y}]\n{BOX}'
                    for k, (x, y) in enumerate([(0.42, 0), (-0.42, 0), (0, 0.42), (0, -0.42),
                                                (0.3, 0.3), (0.3, -0.3), (-0.3, 0.3),
                                                (-0.3, -0.3)]))
    s, _ = run(g_scenario(tmp_path, (1.5, 0.4), (0.8, -0.9), extra=extra), tmp_path)
    assert not s["success"]
    assert "no collision-free way for the base" in s["failure_reason"]
    assert all(o["pushed_m"] <= 0.01 for o in s["objects"].values())


def make_ctx(world, targets=None):
    from dataclasses import replace

    py_trees.blackboard.Blackboard.clear()
    sc = load_scenario(mission="G")
    sc = replace(sc, world=world, targets=dict(sc.targets, **(targets or {})))
    return MissionContext(KinematicSim(world), sc, out=None)


def tick_until_done(ctx, behaviour, monitor, limit_s=120.0):
    behaviour.setup_with_descendants()
    while True:
        ctx.update_state()
        behaviour.tick_once()
        monitor.sample(ctx.time)
        if behaviour.status != py_trees.common.Status.RUNNING or ctx.time > limit_s:
            return behaviour.status
        ctx.robot.advance(ctx.dt)


def test_a_placed_object_beside_the_platform_is_not_swept_by_a_turn_in_place():
    # The box sits left of the body, inside the circle the platform sweeps: turning the
    # shorter way (right, theta increasing) to face backwards would knock it.
    box = Box.on_floor("placed", 0.0, -0.29, size=(0.1, 0.1, 0.12))
    world = World(boxes=(box,))
    ctx = make_ctx(world, {"object": "placed", "known_object_position": (0.0, -0.29)})
    monitor = ObjectMonitor(ctx.robot, ["placed"], TURTLEBOT)
    drive = DriveBase("drive", ctx, lambda: (np.array([-1.2, 0.0]), math.pi))
    assert tick_until_done(ctx, drive, monitor) == py_trees.common.Status.SUCCESS
    pose = ctx.robot.ground_truth_pose()
    assert np.hypot(pose[0] + 1.2, pose[1]) < 0.03
    assert abs(math.remainder(pose[2] - math.pi, 2 * math.pi)) < 0.03
    assert monitor.tracks["placed"].max_pushed == 0.0


def test_approach_pose_from_the_robot_side_or_a_free_side():
    box = Box.on_floor("box", 1.0, 0.0, size=(0.1, 0.1, 0.12))
    ctx = make_ctx(World(boxes=(box,)), {"object": "box", "known_object_position": (1.0, 0)})
    base, heading, cup = approach_pose(ctx, (1.0, 0.0), 0.35, "robot")
    assert heading == pytest.approx(0.0, abs=1e-9)
    assert cup == pytest.approx([0.65, 0.0])
    assert base[0] < cup[0]
    base, heading, _ = approach_pose(ctx, (1.0, 0.0), 0.35, "+y")
    assert heading == pytest.approx(-math.pi / 2) and base[1] > 0.35
    # A crate where the robot-side base would stand: the next free side is taken.
    crate = Box.on_floor("crate", 0.3, 0.0, size=(0.1, 0.1, 0.12))
    ctx = make_ctx(World(boxes=(box, crate)), {"object": "box",
                                               "known_object_position": (1.0, 0.0)})
    base, heading, _ = approach_pose(ctx, (1.0, 0.0), 0.35, "robot")
    assert abs(heading) > 0.1
    assert np.hypot(*(base - [0.3, 0.0])) > 0.177 + 0.07


def d_scenario(tmp_path, locations, start=(0.0, 0.0, 0.0)):
    path = tmp_path / "d.toml"
    path.write_text(f'[mission]\nname = "D"\n[robot]\nstart_pose = {list(start)}\n'
                    f'[targets]\nlocations = {[list(x) for x in locations]}\n')
    return load_scenario(path, mission="D")


def test_task_d_reaches_all_four_report_configurations(tmp_path):
    s, _ = run(load_scenario(mission="D"), tmp_path)
    assert s["success"], s["failure_reason"]
    reached = [t for t in s["subtasks"] if t["name"].startswith("GoToLocation")]
    assert [t["outcome"] for t in reached] == ["SUCCESS"] * 4
    assert all(t["final_error"] < 0.01 for t in reached)
    assert s["max_joint_limit_violation_rad"] == 0.0


@pytest.mark.parametrize("target", [(-1.2, 0.3, -0.2, 2.8), (0.2, -1.0, -0.15, -1.4),
                                    (0.4, 0.0, -0.25, math.pi)])
def test_task_d_target_behind_or_beside_the_base(tmp_path, target):
    s, _ = run(d_scenario(tmp_path, [target]), tmp_path)
    assert s["success"], s["failure_reason"]
    assert s["max_joint_limit_violation_rad"] == 0.0


def test_configuration_base_pose_points_the_arm_along_the_yaw():
    ctx = make_ctx(World())
    target = [1.0, 0.5, -0.2, 2.0]
    base, heading = configuration_base_pose(ctx, target, 0.0)
    q = np.array([*base, heading, *ctx.scenario.home_arm])
    assert ctx.whole.ee_yaw(q) == pytest.approx(2.0)
    assert ctx.whole.ee_position(q)[:2] == pytest.approx([1.0, 0.5])
