"""MuJoCo's warnings reach the simulator (and the run's log), never MUJOCO_LOG.TXT."""

from __future__ import annotations

import gc
import json

import mujoco
import pytest

from taskprio.logging import read_log, topics
from taskprio.missions import load_scenario, run_mission
from taskprio.missions import runner as runner_module
from taskprio.sim.mujoco import MujocoSim
from taskprio.sim.world import World

FREE_BALL = '<mujoco><worldbody><body><freejoint/><geom size="0.1"/></body></worldbody></mujoco>'


def _make_unstable(sim: MujocoSim) -> None:
    sim.data.qvel[:] = 1e300
    sim.advance(0.008)


def test_a_warning_goes_to_the_simulator_not_to_a_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    sim = MujocoSim(World(), render=False)
    _make_unstable(sim)
    warnings = sim.pop_warnings()
    assert len(warnings) == 1 and "simulation is unstable" in warnings[0]
    assert sim.pop_warnings() == []
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    del sim
    gc.collect()
    # With no simulator alive, a warning becomes a Python warning (still no file).
    model = mujoco.MjModel.from_xml_string(FREE_BALL)
    data = mujoco.MjData(model)
    data.qvel[:] = 1e300
    with pytest.warns(RuntimeWarning, match="MuJoCo: .*unstable"):
        mujoco.mj_step(model, data)
    assert list(tmp_path.iterdir()) == []


def test_a_mission_logs_the_simulators_warnings(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    real_make_sim = runner_module.make_sim

    def unstable_once(kind, world):
        sim = real_make_sim("mujoco", world)
        advance, state = sim.advance, {"done": False}

        def advance_and_break(dt):
            if not state["done"] and sim.time > 0.5:
                state["done"] = True
                sim.data.qvel[:] = 1e300  # MuJoCo warns and resets the simulation
            advance(dt)

        sim.advance = advance_and_break
        return sim

    monkeypatch.setattr(runner_module, "make_sim", unstable_once)
    scenario = load_scenario(mission="D*")
    scenario = type(scenario)(**{**scenario.__dict__, "timeout_s": 2.0})
    result = run_mission(scenario, sim="mujoco", out_dir=tmp_path / "run", quiet=True,
                         make_plots=False)
    assert result.summary["simulator_warnings"] == 1
    texts = [m.message.data for m in read_log(tmp_path / "run").messages
             if m.topic == topics.SIM_WARNINGS]
    assert len(texts) == 1 and "simulation is unstable" in texts[0]
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["simulator_warnings"] == 1
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
