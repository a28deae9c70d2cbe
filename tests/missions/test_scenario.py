"""Scenario files: the shipped ones load, bad ones fail naming the file, key and value."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taskprio.missions import ScenarioError, default_scenario_path, load_scenario, mission_names


@pytest.mark.parametrize("mission", mission_names())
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
        ('walls = 3\n[mission]\nname = "D*"\n[targets]\nlocations = [[1, 2, 3]]\n',
         ["walls = 3", "must be an array of tables ([[walls]])"]),
        ('obstacles = [1]\n[mission]\nname = "D*"\n[targets]\nlocations = [[1, 2, 3]]\n',
         ["obstacles[0] = 1", "must be a table"]),
        ('[mission]\nname = "E"\n[[boxes]]\nname = "b"\nposition = [0.3, 0]\ncolour = 1\n'
         '[targets]\nobject = "b"\n', ["boxes[0].colour", "unknown key", "marker_id"]),
        ('[mission]\nname = "D*"\n[[walls]]\nstart = [0, 0]\nend = [1, 0]\n[[walls]]\n'
         'start = [0, 1]\nend = [1, 1]\nwidth = 2\n[targets]\nlocations = [[1, 2, 3]]\n',
         ["walls[1].width", "unknown key", "thickness"]),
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


E_BOX = ('[mission]\nname = "E"\n[[boxes]]\nname = "b"\nposition = [0.3, 0]\n'
         '[targets]\nobject = "b"\n')
G_HEAD = '[mission]\nname = "G"\n[[boxes]]\nname = "b"\nposition = [1.5, 0.4]\n'


@pytest.mark.parametrize(
    ("text", "fragments"),
    [
        ('[mission]\nname = "D*"\n[controller]\ncontrol_rate_hz = 1e9\n'
         '[targets]\nlocations = [[1, 0, -0.2]]\n',
         ["controller.control_rate_hz = 1000000000.0", "between 5 and 250 Hz"]),
        ('[mission]\nname = "D*"\n[controller]\ncontrol_rate_hz = 0.5\n'
         '[targets]\nlocations = [[1, 0, -0.2]]\n', ["controller.control_rate_hz = 0.5"]),
        (E_BOX.replace("[0.3, 0]", "[0.1, 0.05]"),
         ["boxes[0].position = [0.1, 0.05, -0.06]", "start footprint"]),
        (E_BOX.replace("[0.3, 0]", "[0.3, 0, 0.2]"), ["boxes[0].position", "below the floor"]),
        (E_BOX.replace("[0.3, 0]", "[0.3, 0, -3.0]"), ["boxes[0].position", "floats"]),
        (E_BOX.replace("[0.3, 0]", "[0.3, 0]\nsize = [0.1, 0.1, 0.03]"),
         ["targets.object = 'b'", "outside the heights the cup reaches"]),
        (E_BOX.replace('[mission]\nname = "E"\n',
                       '[mission]\nname = "E"\n[robot]\nstart_pose = [1e308, 0, 0]\n'),
         ["robot.start_pose", "1e+308", "10 km"]),
        (E_BOX.replace('[mission]\nname = "E"\n',
                       '[mission]\nname = "E"\n[robot]\nstart_pose = [0, 0, 1e308]\n'),
         ["robot.start_pose", "theta"]),
        (E_BOX.replace('[mission]\nname = "E"\n',
                       '[mission]\nname = "E"\n[robot]\nstart_pose = [500, 0, 0]\n'),
         ["boxes[0].position", "from the robot's start pose", "within 100 m"]),
        (E_BOX + '[[walls]]\nstart = [-1, 0]\nend = [1, 0]\n',
         ["walls[0]", "runs through the robot's start footprint"]),
        (E_BOX + '[[obstacles]]\ncentre = [0.3, 0.05]\n', ["boxes[0].position", "obstacles[0]"]),
        (E_BOX + '[[boxes]]\nname = "c"\nposition = [0.32, 0.02]\n',
         ["boxes[1].position", "overlaps boxes[0] ('b')"]),
        (E_BOX + '[[boxes]]\nname = "b"\nposition = [1.0, 1.0]\n',
         ["boxes[1].name = 'b'", "unique"]),
        (G_HEAD + '[[walls]]\nstart = [0.8, -2]\nend = [0.8, 0]\n'
                  '[targets]\nobject = "b"\nplace = [0.8, -0.9]\n',
         ["targets.place = [0.8, -0.9]", "inside walls[0]"]),
        (G_HEAD + '[[obstacles]]\ncentre = [0.85, -0.9]\nradius = 0.1\n'
                  '[targets]\nobject = "b"\nplace = [0.8, -0.9]\n',
         ["targets.place = [0.8, -0.9]", "inside obstacles[0]"]),
        (G_HEAD + '[targets]\nobject = "b"\nplace = [5000, 0]\n',
         ["targets.place = [5000.0, 0.0]", "within 100 m"]),
    ],
)
def test_scenarios_that_make_no_sense_together_are_rejected(tmp_path, text, fragments):
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and "\n" not in message
    for fragment in fragments:
        assert fragment in message, message


def test_neighbours_that_only_touch_are_fine(tmp_path):
    # A box touching another one and a wall, a place target beside a post: all valid.
    text = (G_HEAD + '[[boxes]]\nname = "c"\nposition = [1.6, 0.4]\n'
            '[[walls]]\nstart = [1.45, 1.0]\nend = [1.45, 0.5]\nthickness = 0.1\n'
            '[[obstacles]]\ncentre = [0.8, -0.6]\nradius = 0.2\n'
            '[targets]\nobject = "b"\nplace = [0.8, -0.9]\n')
    sc = load_scenario(write(tmp_path, text))
    assert [b.name for b in sc.world.boxes] == ["b", "c"]


@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        ('[mission]\nname = "D*"\n'.encode("utf-16"), "UTF-16"),
        (b'# caf\xe9\n[mission]\nname = "D*"\n', "byte 0xe9 on line 1"),
        (bytes(range(128, 256)) * 4, "not UTF-8"),
    ],
)
def test_scenarios_that_are_not_utf8_are_rejected(tmp_path, data, fragment):
    path = tmp_path / "enc.toml"
    path.write_bytes(data)
    with pytest.raises(ScenarioError, match=fragment) as info:
        load_scenario(path)
    assert str(path) in str(info.value)


def test_utf8_with_a_byte_order_mark_is_read(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + E_BOX.encode())
    assert load_scenario(path).name == "E"


def test_a_huge_value_is_quoted_in_one_short_line(tmp_path):
    numbers = ", ".join(["1.5"] * 150_000)  # 750 kB on one key
    path = write(tmp_path, f'[mission]\nname = "D*"\n[targets]\nlocations = [[{numbers}]]\n')
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert "targets.locations[0]" in message and len(message) < 400
    big = tmp_path / "big.toml"
    big.write_text(f'[mission]\nname = "D*"\n[targets]\nlocations = [[{numbers * 10}]]\n')
    with pytest.raises(ScenarioError, match="too large for a scenario file"):
        load_scenario(big)


@pytest.mark.parametrize(
    ("position", "fragment"),
    [([0.9, 0.0], "the cup gets no closer than"),         # too far for the arm alone
     ([0.2, 0.35], "behind the arm's sweep")],             # to the right: q1 would be > pi/2
)
def test_arm_only_missions_reject_objects_out_of_the_arms_reach(tmp_path, position, fragment):
    for mission in ("E", "F"):
        text = E_BOX.replace('name = "E"', f'name = "{mission}"').replace(
            "[0.3, 0]", str(position))
        with pytest.raises(ScenarioError) as info:
            load_scenario(write(tmp_path, text))
        message = str(info.value)
        assert "targets.object = 'b'" in message and "out of the arm's reach" in message
        assert fragment in message, message
    # The whole robot drives there in G: the same object is fine.
    text = G_HEAD.replace("[1.5, 0.4]", str(position)) + (
        '[targets]\nobject = "b"\nplace = [0.8, -0.9]\n')
    assert load_scenario(write(tmp_path, text)).name == "G"


def test_arm_reach_agrees_with_the_kinematics():
    from taskprio.missions.scenario_checks import arm_reach_problem
    from taskprio.robots import turtlebot_swiftpro

    robot = turtlebot_swiftpro()
    rng = np.random.default_rng(3)
    for _ in range(300):
        q = np.array([*rng.uniform(-3, 3, 3), rng.uniform(-1.57, 1.57),
                      *rng.uniform(-1.57, 0.05, 2), 0.0])
        assert arm_reach_problem(q[:3], robot.ee_position(q)) is None
        # 0.6 m higher: above anything the cup reaches.
        p = robot.ee_position(q) - [0.0, 0.0, 0.6]
        assert arm_reach_problem(q[:3], p) is not None
