"""Mission I in a pocket (slow, kinematic): the boxes stand in corners of a small room and
their places at the end and by the side wall of a pocket 0.95 m wide, the second next to
the first once it is placed. The base picks and places there with the whole robot, keeps
its footprint off every wall (the base-clearance task) and gets out again each time (it
backs away from a box it has just put down)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests.helpers import box_toml, rectangle_walls_toml

POCKET = """
[mission]
name = "I"
description = "Mission I in a pocket: boxes and places next to wall corners"
timeout_s = 600
camera_rate_hz = 0.5
log_rate_hz = 10

[robot]
start_pose = [1.2, 1.8, 0.0]
start_arm = [0.0, 0.0, 0.0, 0.0]

[controller]
max_velocity = [0.3, 0.6, 1.0, 1.0, 1.0, 1.0]
obstacle_activation = 0.27
obstacle_release = 0.32
obstacle_gain = 0.2

[world]
seed = 3
lidar_noise = 0.005
wheel_radius_error = [0.004, -0.002]
wheel_track_error = 0.01
encoder_noise = 0.002
kinematic_camera = true

""" + rectangle_walls_toml(4.0, 3.0) + """
# The pocket: x in [2.8, 4], y in [0, 0.95], open to the west.
[[walls]]
start = [2.8, 0.95]
end = [4.0, 0.95]

# Two boxes in corners of the room, 0.24-0.28 m from both walls.
""" + box_toml("box1", 0.24, 2.76, 1) + "\n" + box_toml("box2", 3.72, 2.72, 2) + """

[targets]
marker_ids = [1, 2]
# At the pocket's end (0.24 m from it) and 0.26 m from its side wall.
places = [[3.76, 0.5], [3.2, 0.26]]
object_size = [0.10, 0.10, 0.12]
marker_size = 0.075
clearance = 0.06
place_clearance = 0.01
vicinity_distance = 0.6
place_distance = 0.5
detection_range = 2.5
map_size = 8.0
wall_timeout_s = 300.0
"""


@pytest.mark.slow
def test_mission_i_in_a_pocket_keeps_off_the_walls_and_gets_out(tmp_path):
    scenario = tmp_path / "pocket.toml"
    scenario.write_text(POCKET)
    out = tmp_path / "run"
    # A process of its own, as a user runs it (and as the other mission I tests).
    cmd = [sys.executable, "-m", "taskprio.cli", "mission", "I", "--sim", "kinematic",
           "--scenario", str(scenario), "--out", str(out), "--quiet", "--no-plots"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode in (0, 1), done.stderr[-2000:]
    s = json.loads((out / "summary.json").read_text())
    assert s["success"], s["failure_reason"]
    assert s["objects_placed"] == 2
    assert max(s["placed_error_m"].values()) <= 0.03, s["placed_error_m"]
    # The whole footprint (body and platform) kept off every wall, all run.
    assert s["min_wall_clearance_m"] > 0.01
    # Nothing pushed: the first placed box is an obstacle when the second is placed by it.
    pushed = {k: o["pushed_m"] for k, o in s["objects"].items()}
    assert max(pushed.values()) <= s["push_tolerance_m"], pushed
    subtasks = {t["name"] for t in s["subtasks"]}
    assert "Back away from the place" in subtasks
