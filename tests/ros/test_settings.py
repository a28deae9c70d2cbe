"""The [ros] scenario section (no ROS needed)."""

from __future__ import annotations

from pathlib import Path

import pytest

from taskprio.missions import default_scenario_path, load_scenario
from taskprio.ros.settings import (
    RosSettings,
    RosSettingsError,
    load_ros_settings,
    parse_ros_section,
)


def test_defaults_are_the_course_names() -> None:
    s = parse_ros_section(None)
    assert s == RosSettings()
    assert s.joint_states_topic == "/turtlebot/joint_states"
    assert s.arm_command_topic == "/turtlebot/swiftpro/joint_velocity_controller/command"
    assert s.wheel_command_topic == "/turtlebot/kobuki/commands/wheel_velocities"
    assert s.pump_service == "/turtlebot/swiftpro/vacuum_gripper/set_pump"
    assert s.lidar_topic == "/turtlebot/kobuki/sensors/rplidar"
    assert s.ground_truth_topic == "/turtlebot/kobuki/odom_ground_truth"
    assert s.arm_joint_names == tuple(f"swiftpro/joint{i}" for i in range(1, 5))
    assert s.state_timeout_s == 0.2


def test_every_name_is_configurable(tmp_path: Path) -> None:
    path = tmp_path / "g.toml"
    path.write_text(default_scenario_path("G").read_text() + """
[ros]
joint_states_topic = "/robot/joint_states"
wheel_command_topic = "/robot/wheels"
arm_joint_names = ["a1", "a2", "a3", "a4"]
state_timeout_s = 0.3
pump_off_on_abort = true
""")
    assert load_scenario(path).name == "G"  # the mission parser accepts the section
    s = load_ros_settings(path)
    assert s.joint_states_topic == "/robot/joint_states"
    assert s.wheel_command_topic == "/robot/wheels"
    assert s.arm_joint_names == ("a1", "a2", "a3", "a4")
    assert s.state_timeout_s == 0.3 and s.pump_off_on_abort
    assert s.arm_command_topic == RosSettings().arm_command_topic


@pytest.mark.parametrize(("table", "message"), [
    ({"joint_states_topic": "joints"}, "ros.joint_states_topic = 'joints': must be a global"),
    ({"lidar_topic": "/a//b"}, "ros.lidar_topic = '/a//b'"),
    ({"lidar_topic": 3}, "ros.lidar_topic = 3"),
    ({"state_timeout_s": 0}, "ros.state_timeout_s = 0: must be a positive"),
    ({"period_margin_s": float("nan")}, "ros.period_margin_s = nan"),
    ({"pump_off_on_abort": "yes"}, "must be true or false"),
    ({"arm_joint_names": ["a", "b"]}, "must be a list of 4 different joint names"),
    ({"wheel_joint_names": ["swiftpro/joint1", "w"]}, "must differ from the arm joint names"),
    ({"joint_state_topic": "/x"}, "ros.joint_state_topic = '/x': unknown key"),
])
def test_bad_values_are_named(table: dict, message: str) -> None:
    with pytest.raises(RosSettingsError, match=r"^f\.toml: ") as err:
        parse_ros_section(table, "f.toml")
    assert message in str(err.value)
