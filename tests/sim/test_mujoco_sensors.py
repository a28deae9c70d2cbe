"""Camera intrinsics/extrinsics, ArUco textures and the lidar of the MuJoCo simulator."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from taskprio.perception.markers import aruco_dictionary
from taskprio.sim.world import Box, Wall, World

mujoco_sim = pytest.importorskip("taskprio.sim.mujoco")
MujocoSim = mujoco_sim.MujocoSim


def _world_to_camera(sim: MujocoSim, p_world: np.ndarray) -> np.ndarray:
    """A NED world point in the camera's optical frame, using only public quantities."""
    x, y, th = sim.ground_truth_pose()
    c, s = math.cos(th), math.sin(th)
    world_T_base = np.array([[c, -s, 0, x], [s, c, 0, y], [0, 0, 1, 0], [0, 0, 0, 1]])
    T = world_T_base @ sim.camera_info().base_T_camera
    return (np.linalg.inv(T) @ np.r_[p_world, 1.0])[:3]


def test_camera_info_numbers() -> None:
    sim = MujocoSim(World())
    info = sim.camera_info()
    f = 240 / math.tan(math.radians(21))
    np.testing.assert_allclose(info.K, [[f, 0, 319.5], [0, f, 239.5], [0, 0, 1]])
    assert (info.width, info.height) == (640, 480)
    R = info.base_T_camera[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    # Optical z looks forward and a little down (+z in R), optical x to the robot's right.
    assert R[0, 2] > 0.9 and R[2, 2] > 0 and R[1, 0] == pytest.approx(1.0)


def test_camera_renders_a_box_where_the_intrinsics_predict() -> None:
    rng = np.random.default_rng(3)
    pose = (0.4, -0.3, 0.5)
    for _ in range(3):
        # A red box 0.6-1.0 m in front of the camera, somewhat off-axis.
        d, a = rng.uniform(0.6, 1.0), rng.uniform(-0.3, 0.3)
        bx = pose[0] + d * math.cos(pose[2] + a)
        by = pose[1] + d * math.sin(pose[2] + a)
        box = Box.on_floor("red", bx, by, size=(0.04, 0.04, 0.04), rgba=(1.0, 0.0, 0.0, 1.0))
        sim = MujocoSim(World(start_pose=pose, boxes=(box,)))
        img = sim.camera_image()
        assert img.shape == (480, 640, 3) and img.dtype == np.uint8
        p_cam = _world_to_camera(sim, sim.object_position("red"))
        u, v, _ = sim.camera_info().K @ (p_cam / p_cam[2])
        r, g, b = (int(c) for c in img[round(v), round(u)])
        assert r > 100 and g < 60 and b < 60, f"pixel ({u:.1f}, {v:.1f}) is {(r, g, b)}"
        mask = (img[:, :, 0] > 100) & (img[:, :, 1] < 60) & (img[:, :, 2] < 60)
        rows, cols = np.nonzero(mask)
        # The silhouette of a small cube is centred on its centre's projection.
        assert abs(cols.mean() - u) < 2.0 and abs(rows.mean() - v) < 3.0
        sim.close()


@pytest.mark.parametrize(("face", "yaw"), [("-x", 0.0), ("+x", math.pi),
                                           ("+y", math.pi / 2), ("-y", -math.pi / 2)])
def test_marker_texture_decodes_upright_at_the_right_pose(face: str, yaw: float) -> None:
    """Each side face shows its marker, not mirrored (the id decodes), upright (corner 0
    top-left), and solvePnP with camera_info() finds it where the face is."""
    size, ms = 0.1, 0.08
    box = Box.on_floor("m", 0.6, 0.05, size=(size,) * 3, yaw=yaw, marker_id=7,
                       marker_size=ms, marker_faces=(face,))
    sim = MujocoSim(World(boxes=(box,)))
    img = sim.camera_image()
    detector = cv2.aruco.ArucoDetector(aruco_dictionary())
    corners, ids, _ = detector.detectMarkers(cv2.cvtColor(img, cv2.COLOR_RGB2GRAY))
    assert ids is not None and ids.ravel().tolist() == [7]
    c = corners[0][0]
    assert c[0, 0] < c[1, 0] and c[0, 1] < c[3, 1], f"marker not upright: {c.tolist()}"
    info = sim.camera_info()
    obj = np.array([[-1, 1, 0], [1, 1, 0], [1, -1, 0], [-1, -1, 0]], float) * ms / 2
    ok, _, tvec = cv2.solvePnP(obj, c, info.K, info.dist, flags=cv2.SOLVEPNP_IPPE_SQUARE)
    assert ok
    face_centre = np.array([0.6 - size / 2, 0.05, -size / 2])  # the face toward the robot
    np.testing.assert_allclose(tvec.ravel(), _world_to_camera(sim, face_centre), atol=0.01)


def test_top_marker_decodes_from_above() -> None:
    import mujoco

    box = Box.on_floor("m", 1.0, 0.0, size=(0.1,) * 3, marker_id=3, marker_size=0.08,
                       marker_faces=("top",))
    sim = MujocoSim(World(boxes=(box,)))
    img = sim.render_follow(320, 240)  # the renderer exists now; look straight down
    r = sim._renderer(640, 480)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = [1.0, 0.0, 0.1]
    cam.distance, cam.elevation, cam.azimuth = 0.6, -90.0, 0.0  # image up = north
    r.update_scene(sim.data, camera=cam, scene_option=sim._follow_option)
    img = r.render()
    detector = cv2.aruco.ArucoDetector(aruco_dictionary())
    corners, ids, _ = detector.detectMarkers(cv2.cvtColor(img, cv2.COLOR_RGB2GRAY))
    assert ids is not None and ids.ravel().tolist() == [3]
    c = corners[0][0]
    # Upright with its top edge towards the box's +x (north, image up).
    assert c[0, 0] < c[1, 0] and c[0, 1] < c[3, 1]


def test_camera_sees_the_floor_not_the_robot_base() -> None:
    sim = MujocoSim(World())
    img = sim.camera_image()
    # The bottom rows see the checkered floor in front of the robot (grey, not the black base).
    assert img[-40:].mean() > 90 and img[:40].mean() > 90


def test_follow_view_and_render_disabled() -> None:
    sim = MujocoSim(World())
    img = sim.render_follow(320, 240)
    assert img.shape == (240, 320, 3) and img.std() > 5
    sim.close()
    off = MujocoSim(World(), render=False)
    with pytest.raises(RuntimeError, match="render=False"):
        off.camera_image()


def test_lidar_measures_walls_at_known_distances() -> None:
    walls = (Wall((2.0, -1.0), (2.0, 1.0), thickness=0.05),
             Wall((-1.0, 1.5), (1.0, 1.5), thickness=0.05))
    sim = MujocoSim(World(walls=walls), render=False)
    scan = sim.lidar_scan()
    lx = sim.params.lidar_x
    assert len(scan.ranges) == 360
    ahead = int(np.argmin(np.abs(scan.angles)))
    right = int(np.argmin(np.abs(scan.angles - math.pi / 2)))
    assert scan.ranges[ahead] == pytest.approx(2.0 - 0.025 - lx, abs=0.01)
    # Positive angles are to the robot's right: the east wall (NED +y).
    assert scan.ranges[right] == pytest.approx(1.5 - 0.025, abs=0.01)
    assert np.isinf(scan.ranges[int(np.argmin(np.abs(scan.angles + math.pi / 2)))])
    # The robot's own bodies and arm are not seen.
    assert np.nanmin(scan.ranges) > 1.0
    # Turned to face east, the east wall is ahead.
    sim = MujocoSim(World(start_pose=(0.0, 0.0, math.pi / 2), walls=walls), render=False)
    scan = sim.lidar_scan()
    assert scan.ranges[ahead] == pytest.approx(1.5 - 0.025 - lx, abs=0.01)


def test_lidar_noise_uses_the_world_seed() -> None:
    walls = (Wall((2.0, -1.0), (2.0, 1.0)),)
    a = MujocoSim(World(walls=walls, lidar_noise=0.02, seed=4), render=False).lidar_scan()
    b = MujocoSim(World(walls=walls, lidar_noise=0.02, seed=4), render=False).lidar_scan()
    np.testing.assert_array_equal(a.ranges, b.ranges)
    hit = np.isfinite(a.ranges)
    exact = MujocoSim(World(walls=walls), render=False).lidar_scan().ranges
    err = a.ranges[hit] - exact[hit]
    assert 0.01 < err.std() < 0.03


def test_box_textures_are_cached_by_look_not_by_name_or_place() -> None:
    """A second model of boxes that look the same reuses their face textures (building an
    MJCF is then cheap), and the cached textures are exactly the ones drawn afresh."""
    from taskprio.robots.params import TURTLEBOT
    from taskprio.sim.mujoco.model import ModelSettings, _face_png, build_mjcf

    def world(name: str, x: float, marker: int) -> World:
        return World(boxes=(Box.on_floor(name, x, 0.3, size=(0.1, 0.1, 0.12), marker_id=marker,
                                         marker_size=0.075),))

    settings = ModelSettings()
    _, first = build_mjcf(world("a", 1.0, 7), TURTLEBOT, settings)
    hits = _face_png.cache_info().hits
    _, second = build_mjcf(world("b", 1.7, 7), TURTLEBOT, settings)
    assert _face_png.cache_info().hits >= hits + 6  # all six faces
    assert sorted(first.values()) == sorted(second.values())
    _, other = build_mjcf(world("c", 1.0, 8), TURTLEBOT, settings)
    assert sorted(other.values()) != sorted(first.values())  # another marker, other faces
    box = world("a", 1.0, 7).boxes[0]
    look = (box.size, box.rgba, box.marker_id, box.marker_size, tuple(box.marker_faces))
    assert first["box_a_px.png"] == _face_png.__wrapped__(look, "+x", settings.texture_pixels)


def test_each_image_is_a_new_array() -> None:
    """Images are not copied after rendering: each call must still return its own array."""
    with MujocoSim(World(boxes=(Box.on_floor("b", 1.0, 0.0, size=(0.1, 0.1, 0.12)),))) as sim:
        a, b = sim.camera_image(), sim.camera_image()
        c, d = sim.render_follow(64, 48), sim.render_follow(64, 48)
        assert a.flags.c_contiguous and a.shape == (480, 640, 3)
        assert not np.shares_memory(a, b) and not np.shares_memory(c, d)
        assert np.array_equal(a, b)


def test_depth_image_is_aligned_and_sees_a_box_face_as_low_obstacle_points() -> None:
    from taskprio.navigation.depth_obstacles import depth_points

    pose = (1.0, -0.5, math.pi / 3)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    centre = np.array(pose[:2]) + 1.06 * np.array([c, s])  # near face 1.0 m ahead
    box = Box("b", size=(0.12, 0.12, 0.12), position=(*centre, -0.06), yaw=pose[2])
    sim = MujocoSim(World(start_pose=pose, boxes=(box,)))
    cam = sim.camera_info()
    depth = sim.depth_image()
    assert depth.shape == (cam.height, cam.width) and depth.dtype == np.float32
    # Above the horizon nothing is within range (NaN); the optical axis meets the floor
    # at camera_height / sin(pitch) along it.
    assert np.isnan(depth[0]).all()
    p = sim.params
    col = depth[int(cam.K[1, 2]) - 1: int(cam.K[1, 2]) + 2, int(cam.K[0, 2])]
    seen = depth_points(depth, cam, sim.ground_truth_pose(), p.body_radius)
    local = np.column_stack([c * (seen.obstacles[:, 0] - pose[0]) + s * (seen.obstacles[:, 1]
                                                                       - pose[1]),
                             -s * (seen.obstacles[:, 0] - pose[0]) + c * (seen.obstacles[:, 1]
                                                                        - pose[1])])
    assert len(local) > 20
    assert np.abs(local[:, 0] - 1.0).max() < 0.02 and np.abs(local[:, 1]).max() < 0.08
    assert np.isfinite(col).all()
    empty = MujocoSim(World(start_pose=pose))
    floor = depth_points(empty.depth_image(), cam, pose, p.body_radius)
    assert len(floor.obstacles) == 0 and len(floor.floor) > 1000
    d_axis = empty.depth_image()[int(cam.K[1, 2]), int(cam.K[0, 2])]
    assert abs(d_axis - p.camera_height / math.sin(p.camera_pitch)) < 0.01
