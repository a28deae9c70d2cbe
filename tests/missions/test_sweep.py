"""taskprio sweep: generator, parallel runs, results, reproducible failures (issue 11)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from taskprio.cli import main
from taskprio.missions import load_scenario, run_mission
from taskprio.missions import sweep as sweep_module
from taskprio.missions.sweep import (
    MIN_GAP,
    failure_class,
    generate_layout,
    layout_toml,
    run_sweep,
)


@pytest.mark.parametrize("mission", ["D", "E", "F", "G", "H"])
def test_layouts_are_deterministic_sensible_and_valid_scenarios(mission, tmp_path):
    a, b = generate_layout(mission, 7, 3), generate_layout(mission, 7, 3)
    assert a == b and a != generate_layout(mission, 7, 4)
    path = tmp_path / "x.toml"
    path.write_text(layout_toml(a))
    sc = load_scenario(path, mission=mission)
    assert sc.world.start_pose == tuple(a["robot"]["start_pose"])  # floats exactly
    if mission in ("G", "H"):
        pts = [np.array(sc.world.start_pose[:2]), np.array(sc.targets["place"]),
               *(np.array(bx.position[:2]) for bx in sc.world.boxes)]
        gaps = [np.hypot(*(p - q)) for i, p in enumerate(pts) for q in pts[i + 1:]]
        assert min(gaps) >= MIN_GAP - 1e-9


def test_failure_classes():
    assert failure_class("") == ""
    assert failure_class("outcome: object 'box' was pushed 3.0 cm while not held") == \
        "object pushed"
    assert failure_class("GoToLocation 4: timed out after 60 s with ...") == \
        "timeout: GoToLocation"
    assert failure_class("Drive to pick vicinity: no collision-free way for the base") == \
        "no path for the base"
    # Mission I's failures: the placement miss is not a missing marker.
    assert failure_class("Every wanted object placed: objects placed off their place "
                         "locations (tolerance 3.0 cm): marker 47 3.7 cm") == "placed off target"
    assert failure_class("Every wanted object placed: area explored but objects never "
                         "found: markers [18]") == "marker not found"
    assert failure_class("Every wanted object placed: objects found but not placed: "
                         "markers [4]") == "found, not placed"
    # A goal named by its marker is not a missing marker; faults have classes of their own.
    assert failure_class("Go to pick vicinity: pick vicinity of marker 2 unreachable: no "
                         "free spot") == "goal unreachable"
    assert failure_class("Go to pick vicinity: timed out after 240 s driving to the pick "
                         "vicinity of marker 2") == "timeout: Go to pick vicinity"
    assert failure_class("Detect_ArUco (close): marker 1 not seen again within 20 s") == \
        "marker not found"
    assert failure_class("lidar: no usable scan for 3.0 s (...)") == "lidar fault"
    assert failure_class("robot fault (MotorDriverError): over-current") == "robot fault"


def test_sweep_writes_results_and_reproducible_failed_layouts(tmp_path, monkeypatch):
    real = sweep_module.generate_layout

    def strict(mission, seed, index):  # a placing tolerance no run can meet
        data = real(mission, seed, index)
        data["targets"]["place_tolerance"] = 1e-5
        return data

    monkeypatch.setattr(sweep_module, "generate_layout", strict)
    result = run_sweep("G", 2, seed=3, workers=1, out_dir=tmp_path / "sw", progress=None)
    assert [r["success"] for r in result.records] == [False, False]
    out = tmp_path / "sw"
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert len(rows) == 2 and rows[0]["failure_class"] == "placed off target"
    data = json.loads((out / "sweep.json").read_text())
    assert data["table"][0]["failures"] == {"placed off target": 2}
    assert (out / "failures.png").stat().st_size > 0
    failed = out / "failed" / "G-1.toml"
    again = run_mission(load_scenario(failed, mission="G"), sim="kinematic",
                        out_dir=tmp_path / "again", quiet=True, make_plots=False).summary
    assert again["failure_reason"] == result.records[1]["failure_reason"]
    assert again["sim_time_s"] == result.records[1]["sim_time_s"]


def test_sweep_in_a_process_pool_succeeds(tmp_path):
    result = run_sweep("D*", 2, seed=1, workers=2, out_dir=tmp_path / "sw", progress=None)
    assert result.success_rate == 1.0, [r["failure_reason"] for r in result.records]
    assert not list((tmp_path / "sw" / "failed").iterdir())


def test_sweep_on_a_local_ray_runtime(tmp_path):
    pytest.importorskip("ray")
    result = run_sweep("D*", 2, seed=2, workers=1, out_dir=tmp_path / "sw",
                       ray_address="local", progress=None)
    assert result.success_rate == 1.0
    assert [r["index"] for r in result.records] == [0, 1]


@pytest.mark.slow
def test_sweep_in_mujoco(tmp_path):
    result = run_sweep("G", 1, seed=0, sim="mujoco", workers=1, out_dir=tmp_path / "sw",
                       progress=None)
    assert result.success_rate == 1.0, result.records[0]["failure_reason"]


def test_cli_sweep(tmp_path, capsys):
    assert main(["sweep", "D*", "--n", "1", "--workers", "1", "--quiet",
                 "--out", str(tmp_path / "sw")]) == 0
    assert "100.0%" in capsys.readouterr().out
    assert main(["sweep", "H", "--n", "1", "--sim", "kinematic", "--quiet",
                 "--out", str(tmp_path / "h")]) == 2
    assert main(["sweep", "G", "--n", "0", "--out", str(tmp_path / "g")]) == 2
    assert "--n must be >= 1" in capsys.readouterr().err
