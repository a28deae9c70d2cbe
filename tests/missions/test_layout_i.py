"""Random mission I layouts: valid scenarios, varied, one connected free floor with a loop,
wanted boxes hidden from the start, and a sweep that writes reproducible failed layouts."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from taskprio.missions import layout_i as layout_module
from taskprio.missions import load_scenario
from taskprio.missions.integration_checks import free_floor, reach_problem
from taskprio.missions.layout_i import MIN_GAP_M, _visible, free_space_connected, has_loop
from taskprio.missions.sweep import generate_layout, layout_toml, run_sweep

N = 12


@pytest.fixture(scope="module")
def layouts(tmp_path_factory):
    out = []
    folder = tmp_path_factory.mktemp("layouts")
    for i in range(N):
        data = generate_layout("I", 0, i)
        path = folder / f"{i}.toml"
        path.write_text(layout_toml(data))
        out.append((data, load_scenario(path, mission="I")))  # passes check_scenario
    return out


def test_layouts_are_deterministic() -> None:
    assert generate_layout("I", 3, 1) == generate_layout("I", 3, 1)
    assert generate_layout("I", 3, 1) != generate_layout("I", 3, 2)


def test_layouts_vary(layouts) -> None:
    plans = {d["layout"]["plan"] for d, _ in layouts}
    assert plans == {"block", "rooms"}
    sizes = np.array([(d["layout"]["width"], d["layout"]["height"]) for d, _ in layouts])
    assert sizes.min() >= 5.0 and sizes.max() <= 7.0 and np.ptp(sizes) > 1.0
    assert len({tuple(np.round(s.world.start_pose, 3)) for _, s in layouts}) == N
    assert any(d["layout"]["furniture"] for d, _ in layouts)


def test_free_floor_is_connected_with_a_loop(layouts) -> None:
    for data, s in layouts:
        floor = free_floor(s.world, boxes=False)
        w, h = data["layout"]["width"], data["layout"]["height"]
        assert free_space_connected(floor, w, h), data["mission"]["description"]
        assert has_loop(floor), data["mission"]["description"]


def test_wanted_boxes_are_hidden_reachable_and_apart(layouts) -> None:
    for _, s in layouts:
        t = s.targets
        wanted = [b for b in s.world.boxes if b.marker_id in t["marker_ids"]]
        others = [b for b in s.world.boxes if b.marker_id not in t["marker_ids"]]
        assert len(wanted) == 3 and len(others) == 1 and len(t["places"]) == 3
        floor = free_floor(s.world)
        start = np.array(s.world.start_pose[:2])
        for b in wanted:
            assert not _visible(floor, start, np.array(b.position[:2]))
            world = SimpleNamespace(  # the other boxes in the way
                start_pose=s.world.start_pose, walls=s.world.walls,
                obstacles=s.world.obstacles, boxes=[o for o in s.world.boxes if o is not b])
            assert reach_problem(free_floor(world), b.position[:2],
                                 t["vicinity_distance"]) is None
        pts = [start, *(np.array(b.position[:2]) for b in s.world.boxes),
               *(np.array(p) for p in t["places"])]
        gaps = [np.linalg.norm(p - q) for i, p in enumerate(pts) for q in pts[i + 1:]]
        assert min(gaps) >= MIN_GAP_M - 1e-9
        assert s.world.kinematic_camera and s.world.wheel_track_error != 0.0


def test_connectivity_check_sees_a_walled_off_room() -> None:
    from taskprio.sim.world import Wall

    walls = [Wall((0.0, 0.0), (5.0, 0.0)), Wall((5.0, 0.0), (5.0, 5.0)),
             Wall((5.0, 5.0), (0.0, 5.0)), Wall((0.0, 5.0), (0.0, 0.0))]
    world = SimpleNamespace(start_pose=(1.0, 1.0, 0.0), walls=walls, obstacles=[], boxes=[])
    floor = free_floor(world, boxes=False)
    assert free_space_connected(floor, 5.0, 5.0) and not has_loop(floor)
    world.walls = [*walls, Wall((2.5, 0.0), (2.5, 5.0))]  # the east half is closed off
    assert not free_space_connected(free_floor(world, boxes=False), 5.0, 5.0)
    world.walls = [*walls, Wall((1.5, 2.5), (3.5, 2.5), thickness=1.0)]  # a block: a loop
    floor = free_floor(world, boxes=False)
    assert free_space_connected(floor, 5.0, 5.0) and has_loop(floor)


def test_sweep_of_mission_i_writes_reproducible_failed_layouts(tmp_path, monkeypatch) -> None:
    # A wall-clock budget of about 2 s: the run fails with a named reason, quickly.
    monkeypatch.setattr(layout_module, "WALL_TIME_RATIO", 0.001)
    result = run_sweep("I", 1, seed=5, workers=1, out_dir=tmp_path / "sw", progress=None)
    (rec,) = result.records
    assert not rec["success"] and "wall-clock" in rec["failure_reason"]
    assert rec["objects_total"] == 3 and rec["objects_placed"] == 0
    assert rec["plan"] in ("block", "rooms")
    failed = tmp_path / "sw" / "failed" / "I-0.toml"
    scenario = load_scenario(failed, mission="I")  # the layout file loads as it is
    data = generate_layout("I", 5, 0)
    assert len(scenario.world.walls) == len(data["walls"])
    assert scenario.targets["places"] == [tuple(p) for p in data["targets"]["places"]]
    assert json.loads((tmp_path / "sw" / "sweep.json").read_text())["n"] == 1


def test_wall_clearance_treats_thick_furniture_as_a_rectangle() -> None:
    from taskprio.missions.integration_metrics import wall_distance
    from taskprio.sim.world import Wall

    block = Wall((1.0, 2.0), (3.0, 2.0), thickness=2.0)  # the square [1, 3] x [1, 3]
    world = SimpleNamespace(walls=[block], obstacles=[])
    pts = np.array([[0.5, 2.0], [3.2, 2.0], [2.0, 3.4], [2.0, 2.0], [0.5, 0.5], [2.9, 2.0]])
    np.testing.assert_allclose(wall_distance(world, pts),
                               [0.5, 0.2, 0.4, -1.0, np.hypot(0.5, 0.5), -0.1], atol=1e-12)


def test_failure_class_of_a_stuck_base() -> None:
    from taskprio.missions.sweep import failure_class

    assert failure_class("Go to pick vicinity: pick vicinity not reached after 4 replans: "
                         "stuck (no progress along the path for 6.0 s (1.93 m left))") == \
        "base stuck (DWA)"
    assert failure_class("Every wanted object placed: area explored but objects never "
                         "found: markers [28]") == "marker not found"


def test_time_outs_scale_with_area_and_objects(layouts) -> None:
    from taskprio.missions.layout_i import WALL_TIME_RATIO, mission_timeout_s

    assert mission_timeout_s(36.0, 3) == 2010.0  # the default 6 m x 6 m area
    assert mission_timeout_s(49.0, 3) > mission_timeout_s(25.0, 3)
    assert mission_timeout_s(36.0, 4) > mission_timeout_s(36.0, 3)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="area_m2"):
            mission_timeout_s(bad, 3)
    with pytest.raises(ValueError, match="n_objects"):
        mission_timeout_s(36.0, -1)
    for data, scenario in layouts:
        area = data["layout"]["width"] * data["layout"]["height"]
        assert scenario.timeout_s == pytest.approx(mission_timeout_s(area, 3), abs=10.0)
        assert scenario.targets["wall_timeout_s"] == pytest.approx(
            WALL_TIME_RATIO * scenario.timeout_s, abs=0.1)
    # The shipped scenarios follow the same rule.
    for name, area in (("task_i", 36.0), ("task_i_rooms", 35.0)):
        shipped = load_scenario(Path(layout_module.__file__).parent / "scenarios"
                                / f"{name}.toml", mission="I")
        assert shipped.timeout_s == mission_timeout_s(area, 3)
        # The default wall-clock budget: MuJoCo (about 0.22 s per simulated second) at the
        # full time-out on a machine twice as slow still fits.
        assert shipped.targets["wall_timeout_s"] >= 2 * 0.22 * shipped.timeout_s
