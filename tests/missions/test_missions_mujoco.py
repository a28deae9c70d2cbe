"""Missions in MuJoCo: E, F, G (issue 4) and H with ArUco detection (issue 5). Slow."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from taskprio.logging import read_log, topics
from taskprio.missions import load_scenario, run_mission
from taskprio.sim.world import Box

pytest.importorskip("taskprio.sim.mujoco")

pytestmark = pytest.mark.slow


def run(scenario, tmp_path, name, make_plots=False, **kwargs):
    """A MuJoCo run; the three PNG plots are drawn only where a test asks (they come from
    the log alone and cost 1-3 s a run; drawn and checked once here, on H, whose log has
    the camera images, and on every mission in the kinematic tests)."""
    return run_mission(scenario, sim="mujoco", out_dir=tmp_path / name, quiet=True,
                       make_plots=make_plots, **kwargs)


@pytest.mark.parametrize("mission", ["E", "F", "G"])
def test_pick_missions_succeed_in_mujoco(mission, tmp_path):
    # The video (a follow-camera frame every 0.1 s, then an mp4) is checked on E, the
    # shortest of these missions: on H it cost 15-20 s of rendering.
    video = mission == "E"
    result = run(load_scenario(mission=mission), tmp_path, mission, video=video)
    s = result.summary
    assert s["success"], s["failure_reason"]
    assert s["max_joint_limit_violation_rad"] <= 1e-3
    assert s["simulator"] == "mujoco"
    if video:
        frames = round(s["sim_time_s"] * 10)  # one frame every 0.1 s of simulated time
        assert frames > 50
        assert (result.run_dir / "video.mp4").stat().st_size > 10_000
        import imageio.v2 as imageio

        reader = imageio.get_reader(result.run_dir / "video.mp4")
        try:
            first = reader.get_data(0)
            count = sum(1 for _ in reader)
        finally:
            reader.close()
        assert first.shape == (360, 480, 3) and first.std() > 1.0  # a picture, not blank
        assert abs(count - frames) <= 2, (count, frames)


def test_task_h_picks_places_and_keeps_the_base_away(tmp_path):
    scenario = load_scenario(mission="H")
    result = run(scenario, tmp_path, "H", make_plots=True)
    s = result.summary
    assert s["success"], s["failure_reason"]
    for name in ("errors.png", "velocities.png", "xy_path.png"):
        assert (result.run_dir / name).stat().st_size > 0, name
    assert s["placed_error_m"] < 0.02
    assert s["detection_error_m"] < 0.02
    r_alpha = scenario.controller.obstacle_activation
    assert s["min_obstacle_distance_m"] > r_alpha - 0.01
    log = read_log(result.run_dir / "run.mcap")
    assert topics.CAMERA_COMPRESSED in log.topics()
    assert topics.ARUCO_POSE in log.topics() and topics.ARUCO_DETECTIONS in log.topics()
    distances = [m.message.data for m in log.messages if m.topic == topics.OBSTACLE_DISTANCE]
    assert distances and min(distances) > r_alpha - 0.01
    assert json.loads((result.run_dir / "summary.json").read_text())["success"]


def test_task_h_fails_cleanly_when_the_marker_is_hidden(tmp_path):
    scenario = load_scenario(mission="H")
    box = scenario.world.box("box")
    hidden = replace(box, marker_faces=())
    world = replace(scenario.world, boxes=(hidden,))
    targets = dict(scenario.targets, search_timeout_s=12.0)
    s = run(replace(scenario, world=world, targets=targets), tmp_path, "hidden").summary
    assert not s["success"]
    assert "marker [3] not detected after searching 12 s" in s["failure_reason"]


def test_task_h_is_not_fooled_by_a_distractor_marker(tmp_path):
    scenario = load_scenario(mission="H")
    box = scenario.world.box("box")
    # Another box with marker id 9 beside the target, in view when the robot looks.
    decoy = Box(name="decoy", size=box.size, position=(1.8, 0.1, -0.06), marker_id=9,
                marker_size=box.marker_size)
    world = replace(scenario.world, boxes=(box, decoy))
    result = run(replace(scenario, world=world), tmp_path, "decoy")
    s = result.summary
    assert s["success"], s["failure_reason"]
    assert s["placed_error_m"] < 0.02
    assert set(s["picked_objects"]) == {"box"}
    assert 9 in s["ignored_marker_ids"]  # it was seen, and ignored
    decoy_final = np.array(s["final_object_positions"]["decoy"])
    np.testing.assert_allclose(decoy_final, decoy.position, atol=0.01)  # never touched


def test_task_h_elsewhere_object_behind_the_start_and_place_to_the_side(tmp_path):
    scenario = load_scenario(mission="H")
    box = scenario.world.box("box")
    moved = replace(box, position=(-1.0, 0.9, box.position[2]))  # behind-right of the start
    world = replace(scenario.world, boxes=(moved,))
    targets = dict(scenario.targets, known_object_position=(-0.9, 0.8), place=(0.7, 1.2))
    s = run(replace(scenario, world=world, targets=targets), tmp_path, "elsewhere").summary
    assert s["success"], s["failure_reason"]
    assert s["placed_error_m"] < 0.02


def test_task_g_elsewhere(tmp_path):
    scenario = load_scenario(mission="G")
    box = scenario.world.box("box")
    moved = replace(box, position=(1.2, -0.6, box.position[2]))
    world = replace(scenario.world, boxes=(moved,))
    targets = dict(scenario.targets, known_object_position=(1.2, -0.6), place=(-0.5, 0.6))
    s = run(replace(scenario, world=world, targets=targets), tmp_path, "g-elsewhere").summary
    assert s["success"], s["failure_reason"]
    assert s["placed_error_m"] < 0.02
