"""Mission I's frontier and detection markers (visualization_msgs/MarkerArray): built right,
and readable from a real run's MCAP log by the standard readers (mcap-ros2 and rosbags)."""

from __future__ import annotations

import numpy as np
import pytest

from taskprio.logging import cdr, topics
from taskprio.missions import load_scenario, run_mission
from taskprio.missions.nav_markers import (
    CUBE,
    DELETEALL,
    POINTS,
    SPHERE,
    TEXT_VIEW_FACING,
    detection_markers,
    frontier_markers,
)

MARKER_TOPICS = {topics.FRONTIER_MARKERS, topics.DETECTION_MARKERS}


def _rosbags_decode(data: bytes) -> object:
    typesys = pytest.importorskip("rosbags.typesys")
    store = typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)
    return store.deserialize_cdr(data, "visualization_msgs/msg/MarkerArray")


def test_detection_markers_say_what_each_object_is() -> None:
    msg = detection_markers(3.5, "world_ned", (0.1, 0.1, 0.12),
                            found={1: (1.0, 2.0, -0.12), 2: (4.0, 4.0, -0.12)},
                            placed={2: (3.0, 1.0)}, places={1: (0.5, 0.5), 2: (3.0, 1.0)},
                            distractors={9: (2.0, 2.5)})
    decoded = _rosbags_decode(cdr.encode("visualization_msgs/MarkerArray", msg))
    markers = decoded.markers
    assert markers[0].action == DELETEALL
    texts = {m.text: m for m in markers if m.type == TEXT_VIEW_FACING}
    assert {"id 1 (wanted)", "id 2 (placed)", "id 9 (ignored)", "place 1",
            "place 2"} <= set(texts)
    cubes = {(m.ns, m.id): m for m in markers if m.type == CUBE and m.action == 0}
    assert set(cubes) == {("wanted", 1), ("placed", 2), ("distractors", 9)}
    wanted = cubes[("wanted", 1)]
    assert (wanted.pose.position.x, wanted.pose.position.y) == (1.0, 2.0)
    assert wanted.pose.position.z == pytest.approx(-0.06)  # NED: the box stands on the floor
    assert wanted.scale.z == pytest.approx(0.12)
    placed = cubes[("placed", 2)]
    assert (placed.pose.position.x, placed.pose.position.y) == (3.0, 1.0)
    # Wanted green, distractor red, placed blue.
    assert wanted.color.g > 0.5 > wanted.color.r
    assert cubes[("distractors", 9)].color.r > 0.5 > cubes[("distractors", 9)].color.g
    assert placed.color.b > 0.5 > placed.color.r
    assert all(m.header.frame_id == "world_ned" for m in markers)
    assert markers[1].header.stamp.sec == 3 and markers[1].header.stamp.nanosec == 500_000_000


def test_frontier_markers_show_cells_clusters_and_goal() -> None:
    cells = np.random.default_rng(0).uniform(0, 5, (5000, 2))
    msg = frontier_markers(1.0, "world_ned", cells, [((1.0, 1.0), 40), ((3.0, 2.0), 7)],
                           goal_xy=(1.2, 0.9), blacklisted=[(4.0, 4.0)])
    markers = _rosbags_decode(cdr.encode("visualization_msgs/MarkerArray", msg)).markers
    points = [m for m in markers if m.type == POINTS]
    assert len(points) == 1 and 0 < len(points[0].points) <= 4000  # subsampled
    spheres = {(m.ns, m.id): m for m in markers if m.type == SPHERE}
    assert {("frontier_clusters", 0), ("frontier_clusters", 1), ("frontier_blacklisted", 0),
            ("exploration_goal", 0)} == set(spheres)
    assert spheres[("exploration_goal", 0)].pose.position.x == pytest.approx(1.2)
    assert "40 cells" in {m.text for m in markers}
    empty = frontier_markers(0.0, "world_ned", np.zeros((0, 2)), [])
    assert len(empty["markers"]) == 2  # DELETEALL and an empty cloud: the viewer clears


def test_frontier_markers_show_the_camera_coverage_search() -> None:
    unseen = np.array([[2.0, 2.0], [2.05, 2.0]])
    msg = frontier_markers(1.0, "world_ned", np.zeros((0, 2)), [], goal_xy=(1.0, 1.0),
                           unseen_xy=unseen, viewpoints=[(0.5, 0.5), (3.0, 1.0)])
    markers = _rosbags_decode(cdr.encode("visualization_msgs/MarkerArray", msg)).markers
    clouds = {m.ns: m for m in markers if m.type == POINTS}
    assert len(clouds["camera_unseen"].points) == 2
    assert clouds["camera_unseen"].points[1].x == pytest.approx(2.05)
    views = [m for m in markers if m.ns == "camera_viewpoints"]
    assert [m.pose.position.x for m in views] == pytest.approx([0.5, 3.0])


def test_markers_of_a_short_mission_i_run_decode_with_standard_readers(tmp_path) -> None:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    path = tmp_path / "i.toml"
    text = load_scenario(mission="I").source.read_text()
    path.write_text(text.replace("[targets]\n", "[targets]\nwall_timeout_s = 4\n", 1))
    scenario = load_scenario(path)
    result = run_mission(scenario, sim="kinematic", out_dir=tmp_path / "run", quiet=True,
                         make_plots=False)
    log = result.run_dir / "run.mcap"
    with open(log, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        decoded = [(ch.topic, schema.name, msg, raw.data)
                   for schema, ch, raw, msg in reader.iter_decoded_messages(topics=MARKER_TOPICS)]
    assert {topic for topic, *_ in decoded} == MARKER_TOPICS
    assert {name for _, name, *_ in decoded} == {"visualization_msgs/msg/MarkerArray"}
    frontier = [msg for topic, _, msg, _ in decoded if topic == topics.FRONTIER_MARKERS]
    # The robot starts in an unknown area: there are frontier cells to draw.
    assert any(len(m.points) > 10 for arr in frontier for m in arr.markers if m.type == POINTS)
    detections = [msg for topic, _, msg, _ in decoded if topic == topics.DETECTION_MARKERS]
    places = [m for m in detections[-1].markers if m.ns == "places"]
    assert sorted(m.id for m in places) == [1, 2, 3]
    want = dict(zip(scenario.targets["marker_ids"], scenario.targets["places"], strict=True))
    for m in places:
        assert (m.pose.position.x, m.pose.position.y) == pytest.approx(want[m.id])
    # rosbags' deserializer reads the very same bytes.
    for _, _, msg, raw in decoded[:5]:
        theirs = _rosbags_decode(raw)
        assert [m.ns for m in theirs.markers] == [m.ns for m in msg.markers]
