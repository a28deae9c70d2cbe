"""The mission registry: every mission is one record; users register their own."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import py_trees
import pytest

from taskprio.missions import (
    Mission,
    ScenarioError,
    UnknownMissionError,
    get_mission,
    load_scenario,
    missions,
    register_mission,
    run_mission,
    unregister_mission,
)
from taskprio.missions.behaviours import AdjustEE
from taskprio.missions.subtrees import move
from taskprio.missions.targets import Targets


def test_every_shipped_mission_is_one_record_with_its_parts():
    names = [m.name for m in missions()]
    assert names[:7] == ["D*", "D", "E", "F", "G", "H", "I"]
    for m in missions()[:7]:
        assert m.description and callable(m.build_tree) and callable(m.parse_targets)
        assert m.default_scenario_path().is_file()
        assert load_scenario(mission=m.name).name == m.name
    assert get_mission("integration") is get_mission("I")


def test_targets_are_typed_and_read_as_a_mapping():
    from taskprio.missions.targets import DetectTransportTargets, LocationTargets

    h = load_scenario(mission="H").targets
    assert isinstance(h, DetectTransportTargets)
    assert h["place"] == h.place and "place" in h and "locations" not in h
    assert dict(h)["marker_ids"] == h.marker_ids
    assert isinstance(load_scenario(mission="D").targets, LocationTargets)


def test_an_unknown_mission_names_the_known_ones():
    with pytest.raises(UnknownMissionError, match=r"unknown mission 'Z'; missions: D\*, D, E"):
        get_mission("Z")
    with pytest.raises(ScenarioError, match=r"I \(integration\)"):
        load_scenario(mission="Z")


# ----------------------------------------------------------------------------- a toy mission
@dataclass(frozen=True)
class WaveTargets(Targets):
    """Raise the cup by ``height`` (m) above its home position, then lower it again."""

    height: float


def parse_wave(parser, table, world, mission):
    parser.unknown(table, "targets", {"height"})
    return WaveTargets(parser.number(table, "targets", "height", 0.05, positive=True))


def wave_tree(ctx):
    home = ctx.arm_to_world(ctx.arm.ee_position(np.array(ctx.scenario.home_arm)))
    up = home - np.array([0.0, 0.0, ctx.scenario.targets.height])  # z is down
    return py_trees.composites.Sequence("Wave", memory=True, children=[
        AdjustEE("Adjust_EE", ctx), *move(ctx, "Raise", lambda: up, "arm"),
        *move(ctx, "Lower", lambda: home, "arm")])


@pytest.fixture
def wave(tmp_path):
    path = tmp_path / "wave.toml"
    path.write_text('[mission]\nname = "wave"\ntimeout_s = 60\n\n[targets]\nheight = 0.04\n')
    record = register_mission(Mission("wave", "raise the cup and lower it again", parse_wave,
                                      wave_tree, scenario_file=path, aliases=("w",)))
    yield record
    unregister_mission("wave")


def test_a_registered_mission_runs_in_the_kinematic_simulator(wave, tmp_path):
    scenario = load_scenario(mission="w")  # by its alias, from its default file
    assert scenario.name == "wave" and scenario.targets.height == 0.04
    result = run_mission(scenario, sim="kinematic", out_dir=tmp_path / "run", quiet=True,
                         make_plots=False)
    s = result.summary
    assert s["success"], s["failure_reason"]
    assert [t["name"] for t in s["subtasks"]] == ["Adjust_EE", "Raise", "Lower"]
    assert all(t["final_error"] < 0.01 for t in s["subtasks"])
    assert (tmp_path / "run" / "run.mcap").is_file()


def test_a_registered_mission_checks_its_targets(wave, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[mission]\nname = "wave"\n\n[targets]\nheight = -1\n')
    with pytest.raises(ScenarioError, match=r"targets.height = -1.*> 0"):
        load_scenario(bad)


def test_names_are_not_taken_twice_and_unregistering_removes_aliases(wave):
    with pytest.raises(ValueError, match="already registered: wave"):
        register_mission(Mission("wave", "again", parse_wave, wave_tree))
    with pytest.raises(ValueError, match="already registered: integration"):
        register_mission(Mission("other", "x", parse_wave, wave_tree, aliases=("integration",)))
    unregister_mission("w")
    with pytest.raises(UnknownMissionError):
        get_mission("wave")
    with pytest.raises(UnknownMissionError):
        get_mission("w")


def test_a_record_needs_callables():
    with pytest.raises(ValueError, match="build_tree must be callable"):
        Mission("x", "x", parse_wave, None)  # type: ignore[arg-type]


def test_the_cli_looks_missions_up_in_the_registry(wave, tmp_path, capsys):
    from taskprio.cli import main

    assert main(["scenario", "integration"], exiting=False) == 0
    assert 'name = "I"' in capsys.readouterr().out
    assert main(["mission", "Z", "--sim", "kinematic", "--out", str(tmp_path / "z")],
                exiting=False) == 2
    assert "unknown mission 'Z'; missions: D*, D, E, F, G, H, I (integration)" in (
        capsys.readouterr().err)
    assert main(["sweep", "w", "--n", "1", "--out", str(tmp_path / "s")], exiting=False) == 2
    assert "mission wave has no random layout generator" in capsys.readouterr().err


def test_a_sweep_of_a_camera_mission_needs_a_camera(tmp_path):
    from taskprio.missions.sweep import run_sweep

    with pytest.raises(ValueError, match="mission H needs a camera"):
        run_sweep("H", 1, sim="kinematic", out_dir=tmp_path / "s", progress=None)
    assert not (tmp_path / "s").exists()
