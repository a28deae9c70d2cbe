"""Mission I's pace settings in the scenario: the DWA's drive limits (within the Kobuki's)
and the stall budget, each checked with an error that names the key and the value."""

from __future__ import annotations

import pytest

from taskprio.missions import load_scenario
from taskprio.missions.scenario import ScenarioError
from taskprio.robots.params import TURTLEBOT


def _with(tmp_path, lines: str):
    path = tmp_path / "i.toml"
    text = load_scenario(mission="I").source.read_text()
    text = "\n".join(line for line in text.splitlines()
                     if not any(line.startswith(k) for k in ("drive_velocity", "stall_")))
    path.write_text(text.replace("[targets]\n", f"[targets]\n{lines}\n", 1))
    return load_scenario(path, mission="I")


def test_defaults_drive_within_the_kobuki_limits_and_stall_after_240_s(tmp_path) -> None:
    text = load_scenario(mission="I").source.read_text()
    path = tmp_path / "plain.toml"
    path.write_text("\n".join(line for line in text.splitlines()
                              if not line.startswith("drive_velocity")))
    t = load_scenario(path, mission="I").targets
    assert t["drive_velocity"] == (0.3, 1.0)  # below the Kobuki's limits (SLAM drift)
    assert t["stall_timeout_s"] == 240.0
    # The shipped scenario drives a little slower (SLAM drift along a corridor).
    assert load_scenario(mission="I").targets["drive_velocity"] == (0.3, 1.0)


def test_drive_velocity_and_stall_budget_are_read(tmp_path) -> None:
    t = _with(tmp_path, "drive_velocity = [0.3, 1.0]\nstall_timeout_s = 120").targets
    assert t["drive_velocity"] == (0.3, 1.0)
    assert t["stall_timeout_s"] == 120.0


@pytest.mark.parametrize("value", [f"[{TURTLEBOT.max_linear_velocity + 0.1}, 1.0]",
                                   f"[0.3, {TURTLEBOT.max_angular_velocity + 0.5}]",
                                   "[0.3, -1.0]", "[0.3]", '"fast"'])
def test_bad_drive_velocity_is_refused_by_name(tmp_path, value) -> None:
    with pytest.raises(ScenarioError, match=r"targets\.drive_velocity"):
        _with(tmp_path, f"drive_velocity = {value}")


@pytest.mark.parametrize("value", ["0", "-5", '"long"'])
def test_bad_stall_budget_is_refused_by_name(tmp_path, value) -> None:
    with pytest.raises(ScenarioError, match=r"targets\.stall_timeout_s"):
        _with(tmp_path, f"stall_timeout_s = {value}")
