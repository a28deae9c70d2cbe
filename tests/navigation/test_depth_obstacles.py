"""Low obstacles from depth images (navigation.depth_obstacles) and their memory
(navigation.depth_memory), on synthetic depth images ray-cast against the floor and a box."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taskprio.navigation.depth_memory import DepthMemory
from taskprio.navigation.depth_obstacles import (
    DepthObstacleConfig,
    DepthPoints,
    KeepOut,
    depth_points,
)
from taskprio.perception.camera import camera_info_from_params
from taskprio.robots.params import TURTLEBOT

CAMERA = camera_info_from_params(TURTLEBOT)
BODY = TURTLEBOT.body_radius


def synthetic_depth(face_x: float | None = None, half_width: float = 0.06,
                    height: float = 0.12, camera=CAMERA) -> np.ndarray:
    """Depth along the optical axis (m) of the floor and, if ``face_x`` is given, of the
    near face of a box in the base frame: the plane ``x = face_x`` for ``|y| <= half_width``
    and heights ``0 .. height``; NaN where the ray meets nothing (above the horizon)."""
    vs, us = np.mgrid[0:camera.height, 0:camera.width].astype(float)
    K, T = camera.K, camera.base_T_camera
    rays = np.stack([(us - K[0, 2]) / K[0, 0], (vs - K[1, 2]) / K[1, 1], np.ones_like(us)])
    d = np.tensordot(T[:3, :3], rays, axes=1)  # base frame, optical z component 1
    o = T[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(d[2] > 1e-9, -o[2] / d[2], np.inf)  # the floor z = 0 (z down)
        if face_x is not None:
            tf = np.where(d[0] > 1e-9, (face_x - o[0]) / d[0], np.inf)
            y, z = o[1] + tf * d[1], o[2] + tf * d[2]
            hit = (np.abs(y) <= half_width) & (z <= 0.0) & (z >= -height) & (tf < t)
            t = np.where(hit, tf, t)
    return np.where(np.isfinite(t), t, np.nan).astype(np.float32)


def _to_base(points: np.ndarray, pose) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d = points - np.asarray(pose[:2])
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])


def test_floor_alone_gives_no_obstacles_and_floor_points():
    seen = depth_points(synthetic_depth(), CAMERA, (0.0, 0.0, 0.0), BODY)
    assert len(seen.obstacles) == 0
    assert len(seen.floor) > 1000
    # The floor it sees is ahead of the robot, beyond its footprint, within the range.
    assert (seen.floor[:, 0] > BODY).all() and (np.hypot(*seen.floor.T) < 2.2).all()


@pytest.mark.parametrize("pose", [(0.0, 0.0, 0.0), (2.0, -1.0, math.pi / 2),
                                  (-1.0, 3.0, -2.5)])
def test_box_face_in_front_gives_points_on_it(pose):
    seen = depth_points(synthetic_depth(face_x=1.0), CAMERA, pose, BODY)
    assert len(seen.obstacles) > 20
    local = _to_base(seen.obstacles, pose)
    assert np.abs(local[:, 0] - 1.0).max() < 0.015
    assert np.abs(local[:, 1]).max() < 0.06 + 0.015
    # The floor behind the box is hidden, the floor in front of it is seen.
    floor = _to_base(seen.floor, pose)
    assert not ((floor[:, 0] > 1.02) & (np.abs(floor[:, 1]) < 0.04)).any()


def test_height_band_drops_what_is_above_it():
    # A face 0.6 m tall: only its points up to the band's top (0.30 m) are obstacles, and
    # a band lowered to 0.05 m still sees the face's bottom.
    depth = synthetic_depth(face_x=0.8, height=0.6)
    full = depth_points(depth, CAMERA, (0, 0, 0), BODY)
    low = depth_points(depth, CAMERA, (0, 0, 0), BODY,
                       DepthObstacleConfig(min_height=0.03, max_height=0.05))
    assert 0 < len(low.obstacles) < len(full.obstacles)


def test_nan_inf_and_bad_values_are_no_return():
    depth = synthetic_depth(face_x=1.0)
    depth[:, :200] = np.nan
    depth[:, 200:260] = np.inf
    depth[:, 260:300] = -1.0
    depth[:, 300:320] = 0.0
    seen = depth_points(depth, CAMERA, (0, 0, 0), BODY)
    assert np.isfinite(seen.obstacles).all() and np.isfinite(seen.floor).all()
    assert len(seen.obstacles) > 0
    none = depth_points(np.full((CAMERA.height, CAMERA.width), np.nan), CAMERA,
                        (0, 0, 0), BODY)
    assert none.obstacles.shape == (0, 2) and none.floor.shape == (0, 2)


def test_range_footprint_and_keep_out():
    depth = synthetic_depth(face_x=1.0)
    far = depth_points(depth, CAMERA, (0, 0, 0), BODY, DepthObstacleConfig(max_range=0.8))
    assert len(far.obstacles) == 0
    # A box face inside the footprint (+ margin) is the robot's own.
    own = depth_points(synthetic_depth(face_x=BODY + 0.02), CAMERA, (0, 0, 0), BODY)
    assert len(own.obstacles) == 0
    # A keep-out disc (the cup with a held box) round the face drops it.
    cup = KeepOut(np.array([1.0, 0.0]), np.array([1.0, 0.0]), 0.1)
    kept = depth_points(depth, CAMERA, (0, 0, 0), BODY, keep_out=[cup])
    assert len(kept.obstacles) == 0


def test_bad_inputs_raise_value_errors():
    with pytest.raises(ValueError, match="depth image is"):
        depth_points(np.zeros((10, 10)), CAMERA, (0, 0, 0), BODY)
    with pytest.raises(ValueError, match="base_pose"):
        depth_points(synthetic_depth(), CAMERA, (0, np.nan, 0), BODY)
    with pytest.raises(ValueError, match="min_height"):
        DepthObstacleConfig(min_height=0.4, max_height=0.3)
    with pytest.raises(ValueError, match="stride"):
        DepthObstacleConfig(stride=0)


def test_memory_adds_clears_on_floor_and_forgets():
    mem = DepthMemory(0.05)
    pose = (0.0, 0.0, 0.0)
    mem.update(depth_points(synthetic_depth(face_x=1.0), CAMERA, pose, BODY))
    assert len(mem) > 0 and mem.version == 1
    pts = mem.points()
    assert np.abs(pts[:, 0] - 1.0).max() < 0.03
    # Seen again: nothing changes.
    mem.update(depth_points(synthetic_depth(face_x=1.0), CAMERA, pose, BODY))
    assert mem.version == 1
    # Only those near a point are asked for.
    assert len(mem.points(np.array([5.0, 5.0]), 1.0)) == 0
    # The box is gone: the floor seen there clears it.
    mem.update(depth_points(synthetic_depth(), CAMERA, pose, BODY))
    assert len(mem) == 0 and mem.version == 2
    mem.update(depth_points(synthetic_depth(face_x=1.0), CAMERA, pose, BODY))
    mem.forget(np.array([1.05, 0.0]), 0.15)
    assert len(mem) == 0
    # An image that does not see the cell (turned away) keeps it.
    mem.update(depth_points(synthetic_depth(face_x=1.0), CAMERA, pose, BODY))
    n = len(mem)
    mem.update(depth_points(synthetic_depth(), CAMERA, (0.0, 0.0, math.pi), BODY))
    assert len(mem) == n
    mem.update(DepthPoints(np.zeros((0, 2)), np.zeros((0, 2))))
    assert len(mem) == n
