"""Mission I's scenario checks: every wanted id has one place; each place is inside the area,
clear of walls, posts, boxes and the other places, and reachable by the base; box marker
ids are unique. Errors are one line naming the key and the value; the CLI exits 2."""

from __future__ import annotations

import re

import pytest

from taskprio.cli import main
from taskprio.missions import ScenarioError, load_scenario, run_mission
from tests.helpers import rectangle_walls_toml

DEFAULT = load_scenario(mission="I").source.read_text()
PLACES = re.compile(r"^places = .*$", re.M)


def scenario_text(places: str | None = None, extra_targets: str = "", **replace: str) -> str:
    text = DEFAULT
    if places is not None:
        text = PLACES.sub(lambda _: f"places = {places}", text, count=1)
    for old, new in replace.items():
        old = old.replace("__", " ")
        assert old in text, old
        text = text.replace(old, new, 1)
    if extra_targets:
        text = text.replace("[targets]\n", f"[targets]\n{extra_targets}\n", 1)
    return text


def load(tmp_path, text: str):  # type: ignore[no-untyped-def]
    path = tmp_path / "i.toml"
    path.write_text(text)
    return load_scenario(path)


def rejects(tmp_path, text: str, key: str, pattern: str) -> str:
    with pytest.raises(ScenarioError) as info:
        load(tmp_path, text)
    message = str(info.value)
    assert "\n" not in message
    assert f": {key} = " in message, message
    assert re.search(pattern, message), message
    return message


def test_shipped_layouts_pass() -> None:
    from importlib import resources

    load_scenario(mission="I")
    load_scenario(resources.files("taskprio.missions") / "scenarios" / "task_i_rooms.toml")


def test_places_as_a_table_keyed_by_marker_id(tmp_path) -> None:
    s = load(tmp_path, scenario_text("{ 3 = [5.0, 4.4], 1 = [3.0, 1.0], 2 = [1.0, 4.2] }"))
    assert s.targets["places"] == [(3.0, 1.0), (1.0, 4.2), (5.0, 4.4)]  # marker_ids order


@pytest.mark.parametrize(("places", "key", "pattern"), [
    ("[[3.0, 1.0], [1.0, 4.2]]", "targets.places", r"list of 3 \[x, y\].*got 2"),
    ("{ 1 = [3.0, 1.0], 2 = [1.0, 4.2] }", "targets.places",
     r"no place for wanted marker id\(s\) \[3\]"),
    ("{ 1 = [3.0, 1.0], 2 = [1.0, 4.2], 3 = [5.0, 4.4], 7 = [4.0, 1.0] }",
     "targets.places.7", r"marker id 7 is not wanted"),
    ("{ 1 = [3.0, 1.0], 2 = [1.0, 4.2], 3 = [5.0, 4.4], 01 = [4.0, 1.0] }",
     "targets.places.01", r"marker id 1 has a place already"),
    ("{ 1 = [3.0, 1.0], 2 = [1.0, 4.2], a = [5.0, 4.4] }", "targets.places.a",
     r"not a marker id"),
    ("[[3.0, 1.0], [1.0, 4.2], [5.0]]", r"targets.places[2]", r"list of 2 numbers"),
])
def test_every_wanted_id_has_exactly_one_place(tmp_path, places, key, pattern) -> None:
    rejects(tmp_path, scenario_text(places), key, pattern)


@pytest.mark.parametrize(("places", "key", "pattern"), [
    # On the wall of the centre block (x = 2).
    ("[[3.0, 1.0], [2.0, 3.0], [5.0, 4.4]]", "targets.places[1]", r"inside walls\[7\]"),
    # Inside the closed centre block: no way in.
    ("[[3.0, 1.0], [3.0, 3.0], [5.0, 4.4]]", "targets.places[1]",
     r"out of the base's reach.*cannot get within|out of the base's reach"),
    # Outside the outer walls.
    ("[[3.0, 1.0], [1.0, 4.2], [7.0, 3.0]]", "targets.places[2]", r"outside the area"),
    # On the post.
    ("[[5.3, 1.5], [1.0, 4.2], [5.0, 4.4]]", "targets.places[0]", r"inside obstacles\[0\]"),
    # On top of the distractor, next to another wanted box.
    ("[[1.0, 3.05], [1.0, 4.2], [5.0, 4.4]]", "targets.places[0]",
     r"0\.05 m from boxes\[3\] \('distractor'\)"),
    ("[[3.0, 4.3], [1.0, 4.2], [5.0, 4.4]]", "targets.places[0]", r"from boxes\[2\] \('box3'\)"),
    # Two places on top of each other.
    ("[[3.0, 1.0], [3.1, 1.0], [5.0, 4.4]]", "targets.places[1]",
     r"0\.10 m from targets\.places\[0\]"),
])
def test_place_locations_must_be_free_and_reachable(tmp_path, places, key, pattern) -> None:
    rejects(tmp_path, scenario_text(places), key, pattern)


def test_a_place_in_a_slot_too_narrow_for_the_base_is_rejected(tmp_path) -> None:
    slot = ("[[walls]]\nstart = [4.6, 0.0]\nend = [4.6, 1.2]\n"
            "[[walls]]\nstart = [4.9, 0.0]\nend = [4.9, 1.2]\n\n[[obstacles]]")
    text = scenario_text("[[4.75, 0.4], [1.0, 4.2], [5.0, 4.4]]", **{"[[obstacles]]": slot})
    rejects(tmp_path, text, "targets.places[0]", r"no spot for the base .* clear straight way")
    # The same slot without a place in it is fine.
    load(tmp_path, scenario_text(**{"[[obstacles]]": slot}))


def test_a_place_where_its_own_box_stands_is_allowed(tmp_path) -> None:
    s = load(tmp_path, scenario_text("[[3.0, 1.0], [5.0, 3.0], [5.0, 4.4]]"))
    assert s.targets["places"][1] == (5.0, 3.0)


def test_outside_the_slam_map(tmp_path) -> None:
    rejects(tmp_path, scenario_text(**{"map_size = 16.0": "map_size = 8.0"},
                                    **{"start_pose = [0.7, 0.7, 0.0]":
                                       "start_pose = [0.7, 0.7, 0.0]"}),
            "targets.places[2]", r"outside the SLAM map")


def test_box_marker_ids_must_be_unique(tmp_path) -> None:
    text = scenario_text(**{"marker_id = 9": "marker_id = 2"})
    rejects(tmp_path, text, "boxes[3].marker_id", r"boxes\[1\] carries that marker id already")


def test_a_wanted_id_without_a_box_is_allowed(tmp_path) -> None:
    s = load(tmp_path, scenario_text("[[3.0, 1.0], [1.0, 4.2], [5.0, 4.4], [4.5, 1.0]]",
                                     **{"marker_ids = [1, 2, 3]": "marker_ids = [1, 2, 3, 7]"}))
    assert s.targets["marker_ids"] == [1, 2, 3, 7]


def test_cli_names_the_bad_key_and_exits_2(tmp_path, capsys) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(scenario_text("[[3.0, 1.0], [1.0, 4.2], [7.0, 3.0]]"))
    assert main(["mission", "I", "--scenario", str(path), "--sim", "kinematic",
                 "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "targets.places[2] = [7.0, 3.0]" in err and "outside the area" in err


SMALL_ROOM = """
[mission]
name = "I"
timeout_s = 400
camera_rate_hz = 0.5
log_rate_hz = 5
[robot]
start_pose = [0.6, 0.6, 0.0]
[controller]
max_velocity = [0.3, 0.6, 1.0, 1.0, 1.0, 1.0]
[world]
kinematic_camera = true
""" + rectangle_walls_toml(2.4, 2.4) + """[targets]
marker_ids = [7]
places = [[1.6, 1.6]]
wall_timeout_s = 120
"""


def test_a_wanted_id_that_no_box_carries_fails_never_found(tmp_path) -> None:
    path = tmp_path / "empty.toml"
    path.write_text(SMALL_ROOM)
    s = run_mission(load_scenario(path), sim="kinematic", out_dir=tmp_path / "run",
                    quiet=True, make_plots=False).summary
    assert not s["success"]
    assert "never found" in s["failure_reason"] and "7" in s["failure_reason"]
    assert s["objects_placed"] == 0 and s["explored_fraction"] >= 0.9
