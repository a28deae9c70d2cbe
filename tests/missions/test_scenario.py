"""Scenario files: the shipped ones load, bad ones fail naming the file, key and value."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taskprio.missions import MISSIONS, ScenarioError, default_scenario_path, load_scenario


@pytest.mark.parametrize("mission", sorted(MISSIONS))
def test_shipped_scenarios_load(mission):
    sc = load_scenario(mission=mission)
    assert sc.name == mission
    assert sc.source == default_scenario_path(mission)
    assert sc.controller.tolerance == pytest.approx(0.01)


def test_task_d_has_the_reports_four_configurations():
    sc = load_scenario(mission="D")
    expected = [[2.05, 0.15, -0.18, 0], [1.05, -0.15, -0.25, math.pi / 24],
                [3.0, 0.3, -0.2, math.pi / 12], [2.3, -0.35, -0.137, math.pi / 16]]
    np.testing.assert_allclose(np.array(sc.targets["locations"]), expected, atol=1e-12)
    star = load_scenario(mission="D*")
    np.testing.assert_allclose(np.array(star.targets["locations"]),
                               np.array(expected)[:, :3], atol=1e-12)


def write(tmp_path, text):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("text", "fragments"),
    [
        ('[mission]\nname = "D*"\n[targets]\nlocations = [[1, 2]]\n',
         ["targets.locations[0]", "[1, 2]", "list of 3 or 4 numbers"]),
        ('[mission]\nname = "D*"\nspeed = 3\n[targets]\nlocations = [[1, 2, 3]]\n',
         ["mission.speed", "unknown key"]),
        ('[mission]\nname = "Z"\n', ["mission.name", "'Z'", "must be one of"]),
        ('[mission]\nname = "E"\n[controller]\ndamping = -1\n[[boxes]]\nname = "b"\n'
         'position = [0.3, 0]\n[targets]\nobject = "b"\n', ["controller.damping", "-1", ">= 0"]),
        ('[mission]\nname = "E"\n[controller]\njoint_limit_activation = 0.2\n'
         'joint_limit_release = 0.1\n[[boxes]]\nname = "b"\nposition = [0.3, 0]\n'
         '[targets]\nobject = "b"\n', ["controller.joint_limit_release", "larger"]),
        ('[mission]\nname = "E"\n[[boxes]]\nname = "b"\nposition = [0.3, 0]\n'
         '[targets]\nobject = "c"\n', ["targets.object", "'c'", "['b']"]),
        ('[mission]\nname = "E"\n[robot]\nstart_arm = [0, 0, 1.0, 0]\n[[boxes]]\nname = "b"\n'
         'position = [0.3, 0]\n[targets]\nobject = "b"\n', ["robot.start_arm", "q3 = 1.0"]),
        ('[mission]\nname = "E"\n[[boxes]]\nname = "b"\nposition = [0.3, 0]\nsize = [0, 1, 1]\n'
         '[targets]\nobject = "b"\n', ["boxes[0].size", "positive"]),
        ('[mission]\nname = "G"\n[[boxes]]\nname = "b"\nposition = [0.3, 0]\n'
         '[targets]\nobject = "b"\n', ["targets.place", "required"]),
        ('[mission]\nname = "H"\n[[boxes]]\nname = "b"\nposition = [0.3, 0]\n'
         '[targets]\nobject = "b"\nplace = [1, 1]\n', ["marker_id"]),
        ('[mission\nname = "D*"\n', ["not valid TOML"]),
    ],
)
def test_bad_scenarios_name_file_key_and_value(tmp_path, text, fragments):
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert str(path) in message
    for fragment in fragments:
        assert fragment in message, message


def test_missing_file_and_wrong_mission(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "nope.toml")
    with pytest.raises(ScenarioError, match="not D"):
        load_scenario(default_scenario_path("E"), mission="D")
    with pytest.raises(ScenarioError, match="unknown mission"):
        default_scenario_path("Q")


def test_seed_override_keeps_everything_else():
    sc = load_scenario(mission="G")
    other = sc.with_seed(42)
    assert other.world.seed == 42
    assert other.world.boxes == sc.world.boxes and other.targets == sc.targets
