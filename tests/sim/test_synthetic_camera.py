"""The kinematic simulator's synthetic camera: markers in view are detected where they are,
hidden ones (behind a wall, facing away, out of the field of view) are not."""

from __future__ import annotations

import numpy as np
import pytest

from taskprio.interface import NotAvailableError
from taskprio.perception import MarkerDetector, marker_in_world
from taskprio.sim.kinematic import KinematicSim
from taskprio.sim.world import Box, Wall, World

BOX = Box.on_floor("b", 1.5, 0.3, size=(0.1, 0.1, 0.12), marker_id=3, marker_size=0.075)


def _detect(world: World, pose=(0.0, 0.0, 0.0)):
    sim = KinematicSim(World(**{**world.__dict__, "start_pose": pose}), camera=True)
    det = MarkerDetector(sim.camera_info(), 0.075)
    return sim, det.detect(sim.camera_image())


def test_marker_in_view_is_detected_at_its_pose():
    sim, found = _detect(World(boxes=(BOX,)))
    assert [d.marker_id for d in found] == [3]
    T = marker_in_world(found[0], sim.camera_info(), sim.ground_truth_pose())
    assert np.linalg.norm(T[:3, 3] - [1.45, 0.3, -0.06]) < 0.01
    assert np.allclose(T[:3, 2], [-1.0, 0.0, 0.0], atol=0.05)  # the face looks back at us


def test_hidden_markers_are_not_drawn():
    assert _detect(World(boxes=(BOX,), walls=(Wall((1.0, -1.0), (1.0, 1.0)),)))[1] == []
    assert _detect(World(boxes=(BOX,)), pose=(0.0, 0.0, np.pi))[1] == []  # behind the camera
    back = Box.on_floor("b", 1.5, 0.3, size=(0.1, 0.1, 0.12), marker_id=3, marker_size=0.075,
                        marker_faces=("+x",))
    assert _detect(World(boxes=(back,)))[1] == []  # the marked face looks away


def test_camera_is_off_by_default():
    sim = KinematicSim(World())
    with pytest.raises(NotAvailableError):
        sim.camera_image()
    assert KinematicSim(World(kinematic_camera=True)).camera_info().width == 640
