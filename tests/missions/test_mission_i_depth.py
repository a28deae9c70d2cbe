"""Mission I in MuJoCo with a box whose marker faces away on the way to the wanted one:
the lidar's plane is above it and no image identifies it, so only the depth image shows
it to the navigator; the run must succeed and push nothing (without the depth image the
base pushed it 24 cm)."""

from __future__ import annotations

import pytest

from taskprio.missions import load_scenario, run_mission
from tests.helpers import box_toml, rectangle_walls_toml

SCENARIO = '''
[mission]
name = "I"
description = "a box whose marker faces away stands on the way to the wanted one"
timeout_s = 900
camera_rate_hz = 0.5

[robot]
start_pose = [0.5, 1.0, 0.0]
start_arm = [0.0, 0.0, 0.0, 0.0]

[controller]
max_velocity = [0.3, 0.6, 1.0, 1.0, 1.0, 1.0]
position_gain = 2.0
obstacle_activation = 0.27
obstacle_release = 0.32
obstacle_gain = 0.2

[world]
seed = 3
lidar_noise = 0.01
kinematic_camera = true

WALLS

# Marker only on the face away from the start: the camera cannot identify it on the way.
BOXES

[targets]
marker_ids = [1]
places = [[0.6, 0.4]]
object_size = [0.10, 0.10, 0.12]
marker_size = 0.075
clearance = 0.06
place_clearance = 0.01
vicinity_distance = 0.6
place_distance = 0.5
detection_range = 2.5
map_size = 8.0
drive_velocity = [0.3, 1.0]
'''


@pytest.mark.slow
def test_box_with_its_marker_facing_away_is_not_pushed_in_mujoco(tmp_path):
    pytest.importorskip("taskprio.sim.mujoco")
    path = tmp_path / "hidden.toml"
    boxes = (box_toml("hidden", 1.5, 1.0, 9, ("+x",))
             + "\n" + box_toml("wanted", 3.0, 1.0, 1, ("-x", "+y", "-y")))
    path.write_text(SCENARIO.replace("WALLS\n", rectangle_walls_toml(3.6, 2.0))
                    .replace("BOXES\n", boxes))
    s = run_mission(load_scenario(path), sim="mujoco", out_dir=tmp_path / "run",
                    quiet=True, make_plots=False).summary
    pushed = {k: o["pushed_m"] for k, o in s["objects"].items()}
    assert max(pushed.values()) <= s["push_tolerance_m"], pushed
    assert s["success"], s["failure_reason"]
    assert max(s["placed_error_m"].values()) <= 0.03
    # The depth image saw it (the kinematic simulator has none: no such cells there).
    assert s.get("depth_obstacle_cells", 0) > 0
