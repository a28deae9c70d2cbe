"""ArUco detection and pose estimation against the synthetic renderer's exact ground truth.

Camera: the project's (640 x 480, 42 deg vertical field of view, fx = fy = 625.2 px,
principal point at the pixel-centre image centre (319.5, 239.5)), see
:mod:`taskprio.perception.camera`. Marker: 5 cm, as on the 6 cm boxes of the worlds.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from taskprio.interface import CameraInfo
from taskprio.perception import (
    MarkerDetection,
    MarkerDetector,
    camera_info_from_params,
    marker_in_base,
    marker_in_world,
    world_T_base,
)
from taskprio.perception.camera import base_T_camera_from_params, project_points
from taskprio.perception.synthetic import (
    SyntheticMarker,
    facing_pose,
    marker_corners_px,
    render_markers,
)
from taskprio.robots.params import TURTLEBOT, TurtlebotParams

CAM = camera_info_from_params()
SIZE = 0.05  # m, black square of the markers on the 6 cm boxes

DISTANCES = (0.5, 0.75, 1.0, 1.25, 1.5)
#: Directions of the marker centre: (azimuth right, elevation down), deg.
OFFSETS = ((0.0, 0.0), (-12.0, -8.0), (12.0, 8.0), (12.0, -8.0), (-12.0, 8.0))
#: (tilt from the line of sight, tilt axis in the marker plane), deg.
TILTS = ((0.0, 0.0), (30.0, 0.0), (45.0, 90.0), (45.0, 45.0), (45.0, 0.0))


def _pose(
    distance: float, az: float, el: float, tilt: float, axis: float, roll: float
) -> np.ndarray:
    d = np.array([math.tan(math.radians(az)), math.tan(math.radians(el)), 1.0])
    return facing_pose(
        distance * d / np.linalg.norm(d), tilt_deg=tilt, tilt_axis_deg=axis, roll_deg=roll
    )


def _sweep(quiet_zone: float, noise_std: float, blur_sigma: float) -> dict[float, float]:
    """Largest position error (m) at each distance over the offsets and tilts."""
    det = MarkerDetector(CAM, SIZE, quiet_zone=quiet_zone)
    worst = dict.fromkeys(DISTANCES, 0.0)
    cases = itertools.product(DISTANCES, OFFSETS, TILTS)
    for i, (dist, (az, el), (tilt, axis)) in enumerate(cases):
        T = _pose(dist, az, el, tilt, axis, roll=(17.0 * i) % 90.0)
        img = render_markers(
            CAM.K,
            CAM.width,
            CAM.height,
            [SyntheticMarker(7, SIZE, T, quiet_zone=quiet_zone)],
            noise_std=noise_std,
            blur_sigma=blur_sigma,
            seed=i,
        )
        found = det.detect(img)
        assert [d.marker_id for d in found] == [7], (dist, az, el, tilt, axis)
        err = float(np.linalg.norm(found[0].position_camera - T[:3, 3]))
        worst[dist] = max(worst[dist], err)
    return worst


# Measured maxima (mm) at 0.5 / 0.75 / 1.0 / 1.25 / 1.5 m, OpenCV 5.1, this sweep:
#   box quiet zone 0.1, clean:           0.05 / 0.22 / 1.12 / 5.95 / 13.9
#   box quiet zone 0.1, noise 2:         0.12 / 0.47 / 1.24 / 5.60 / 13.4
#   wide quiet zone 0.25, noise 2:       0.12 / 0.21 / 0.52 / 1.88 / 2.73
#   wide 0.25, noise 2, blur 0.7 px:     0.15 / 0.32 / 3.03 / 5.38 / 11.1
# A 5 cm marker is about 21 px wide at 1.5 m; 1 cm there needs corners to ~0.1 px, which the
# narrow white margin of a 6 cm box (0.6 cell, 1.5 px) or blur do not allow everywhere.
@pytest.mark.parametrize(
    ("quiet_zone", "noise_std", "blur_sigma", "limit_far"),
    [(0.1, 0.0, 0.0, 0.02), (0.1, 2.0, 0.0, 0.02), (0.25, 2.0, 0.0, 0.01), (0.25, 2.0, 0.7, 0.015)],
    ids=["box-clean", "box-noise", "wide-noise", "wide-noise-blur"],
)
def test_position_accuracy_sweep(
    quiet_zone: float, noise_std: float, blur_sigma: float, limit_far: float
) -> None:
    """Position error < 1 cm from 0.5 to 1.25 m in every case, and at 1.5 m with a wide
    white margin; ``limit_far`` bounds the error at 1.5 m."""
    worst = _sweep(quiet_zone, noise_std, blur_sigma)
    print(
        "max position error per distance (mm):", {d: round(e * 1000, 2) for d, e in worst.items()}
    )
    assert worst[0.5] < 0.001
    assert max(e for d, e in worst.items() if d <= 1.25) < 0.01
    assert worst[1.5] < limit_far


def test_pose_fields_and_orientation() -> None:
    T = _pose(0.8, 5.0, 3.0, 30.0, 20.0, roll=40.0)
    img = render_markers(CAM.K, CAM.width, CAM.height, [SyntheticMarker(3, SIZE, T)], seed=1)
    (d,) = MarkerDetector(CAM, SIZE).detect(img)
    assert isinstance(d, MarkerDetection)
    assert d.marker_id == 3
    assert d.corners.shape == (4, 2)
    np.testing.assert_allclose(d.corners, marker_corners_px(CAM.K, SIZE, T), atol=0.05)
    np.testing.assert_allclose(d.position_camera, T[:3, 3], atol=1e-3)
    assert d.distance == pytest.approx(np.linalg.norm(T[:3, 3]), abs=1e-3)
    assert d.reprojection_error_px < 0.1
    R_err = d.camera_T_marker[:3, :3].T @ T[:3, :3]
    angle = math.degrees(math.acos(np.clip((np.trace(R_err) - 1) / 2, -1, 1)))
    assert angle < 2.0
    # IPPE_SQUARE convention: the marker's z axis points back towards the camera.
    assert d.camera_T_marker[:3, 2] @ d.position_camera < 0


def test_ignores_ids_not_allowed() -> None:
    T1 = _pose(0.7, -8.0, 0.0, 0.0, 0.0, roll=0.0)
    T2 = _pose(0.7, 8.0, 0.0, 0.0, 0.0, roll=0.0)
    img = render_markers(
        CAM.K, CAM.width, CAM.height, [SyntheticMarker(4, SIZE, T1), SyntheticMarker(9, SIZE, T2)]
    )
    det = MarkerDetector(CAM, SIZE, allowed_ids=[4, 5])
    found = det.detect(img)
    assert [d.marker_id for d in found] == [4]
    assert det.last_ignored_ids == [9]
    # The list is reset by the next image.
    det.detect(render_markers(CAM.K, CAM.width, CAM.height, []))
    assert det.last_ignored_ids == []


def test_no_marker_gives_empty_list() -> None:
    img = render_markers(CAM.K, CAM.width, CAM.height, [], noise_std=3.0, seed=2)
    det = MarkerDetector(CAM, SIZE)
    assert det.detect(img) == []
    assert det.last_ignored_ids == []


def test_two_markers_both_found() -> None:
    T1 = _pose(0.6, -10.0, 4.0, 20.0, 0.0, roll=10.0)
    T2 = _pose(1.1, 9.0, -3.0, 35.0, 90.0, roll=60.0)
    img = render_markers(
        CAM.K,
        CAM.width,
        CAM.height,
        [SyntheticMarker(1, SIZE, T1), SyntheticMarker(2, SIZE, T2)],
        noise_std=1.0,
        seed=3,
    )
    found = MarkerDetector(CAM, SIZE).detect(img)
    assert [d.marker_id for d in found] == [1, 2]
    np.testing.assert_allclose(found[0].position_camera, T1[:3, 3], atol=2e-3)
    np.testing.assert_allclose(found[1].position_camera, T2[:3, 3], atol=5e-3)


def test_grey_image_accepted() -> None:
    T = _pose(0.6, 0.0, 0.0, 0.0, 0.0, roll=0.0)
    grey = render_markers(CAM.K, CAM.width, CAM.height, [SyntheticMarker(0, SIZE, T)], rgb=False)
    assert grey.ndim == 2
    (d,) = MarkerDetector(CAM, SIZE).detect(grey)
    np.testing.assert_allclose(d.position_camera, T[:3, 3], atol=1e-3)


@pytest.mark.parametrize(
    ("image", "message"),
    [
        (np.zeros((480, 640, 3), dtype=np.float32), "uint8"),
        (np.zeros((0, 640, 3), dtype=np.uint8), "empty"),
        (np.zeros((480, 640, 2), dtype=np.uint8), "shape"),
        (np.zeros((480, 640, 3, 1), dtype=np.uint8), "shape"),
        (np.zeros((240, 320, 3), dtype=np.uint8), "camera is 640 x 480"),
        ([[0, 1], [2, 3]], "numpy array"),
    ],
)
def test_bad_images_raise(image: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        MarkerDetector(CAM, SIZE).detect(image)  # type: ignore[arg-type]


def test_bad_marker_size_raises() -> None:
    with pytest.raises(ValueError, match="marker_size"):
        MarkerDetector(CAM, 0.0)


# ---------------------------------------------------------------------- camera and frames
def test_intrinsics_of_the_project_camera() -> None:
    f = 240.0 / math.tan(math.radians(21.0))
    np.testing.assert_allclose(CAM.K, [[f, 0, 319.5], [0, f, 239.5], [0, 0, 1]])
    assert f == pytest.approx(625.2214, abs=1e-3)
    assert (CAM.width, CAM.height) == (640, 480)
    np.testing.assert_array_equal(CAM.dist, np.zeros(5))


def test_base_T_camera_zero_pitch_axes() -> None:
    T = base_T_camera_from_params(TurtlebotParams(camera_pitch=0.0))
    # optical z = base x, optical x = base y, optical y = base z.
    np.testing.assert_allclose(T[:3, :3], [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], [TURTLEBOT.camera_x, 0.0, -TURTLEBOT.camera_height])


def test_optical_axis_hits_the_floor_where_expected() -> None:
    # Pitched down by p at height h: the optical axis meets the floor (z = 0) at
    # x = camera_x + h / tan(p), after h / sin(p) along the axis.
    p, h, x = TURTLEBOT.camera_pitch, TURTLEBOT.camera_height, TURTLEBOT.camera_x
    assert (p, h, x) == (0.25, 0.10, 0.12)
    point = CAM.base_T_camera @ np.array([0.0, 0.0, h / math.sin(p), 1.0])
    np.testing.assert_allclose(point[:3], [0.12 + 0.391631, 0.0, 0.0], atol=1e-6)
    # Image "up" (optical -y) points up (base -z) and a little backwards.
    up = CAM.base_T_camera[:3, :3] @ np.array([0.0, -1.0, 0.0])
    np.testing.assert_allclose(up, [math.sin(p), 0.0, -math.cos(p)], atol=1e-12)


def test_world_T_base_ned_yaw() -> None:
    T = world_T_base([1.0, 2.0, math.pi / 2])
    # Facing east (theta = +90 deg about z down): base forward = world +y.
    np.testing.assert_allclose(T @ [1.0, 0.0, 0.0, 1.0], [1.0, 3.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(T @ [0.0, 1.0, 0.0, 1.0], [0.0, 2.0, 0.0, 1.0], atol=1e-12)
    with pytest.raises(ValueError, match="base pose"):
        world_T_base([1.0, 2.0])


def _detection_at(camera_T_marker: np.ndarray) -> MarkerDetection:
    t = camera_T_marker[:3, 3]
    return MarkerDetection(
        marker_id=0,
        corners=np.zeros((4, 2)),
        camera_T_marker=camera_T_marker,
        position_camera=t.copy(),
        distance=float(np.linalg.norm(t)),
        reprojection_error_px=0.0,
    )


def test_marker_in_world_hand_computed() -> None:
    # Level camera at (0.12, 0, -0.10) in R; marker 5 cm right, 2 cm up, 1 m ahead of it:
    # optical (0.05, -0.02, 1.0) -> R (0.12 + 1.0, 0.05, -0.10 - 0.02) = (1.12, 0.05, -0.12).
    # Base at (1, 2) facing east (theta = pi/2): world = (1 - 0.05, 2 + 1.12, -0.12).
    cam = camera_info_from_params(TurtlebotParams(camera_pitch=0.0))
    T_cm = facing_pose([0.05, -0.02, 1.0])
    det = _detection_at(T_cm)
    np.testing.assert_allclose(marker_in_base(det, cam)[:3, 3], [1.12, 0.05, -0.12], atol=1e-12)
    T_wm = marker_in_world(det, cam, (1.0, 2.0, math.pi / 2))
    np.testing.assert_allclose(T_wm[:3, 3], [0.95, 3.12, -0.12], atol=1e-12)
    # The marker faces the camera: its z axis points back to the robot (world -y, roughly).
    assert T_wm[1, 2] < -0.9


def test_marker_in_world_end_to_end_with_pitched_camera() -> None:
    # A marker standing on the floor 0.8 m ahead of the base, 5 cm left, facing the robot
    # (normal along world -x for a base at (0.5, -0.3) facing north), centre 3 cm high.
    base = (0.5, -0.3, 0.0)
    p_base = np.array([0.8, -0.05, -0.03])
    base_T_marker = np.eye(4)
    # The robot looks at the printed face: marker x (right of the pattern, as seen) = base
    # +y, marker y (up the pattern) = base -z, marker z (out of the face) = base -x.
    base_T_marker[:3, :3] = np.column_stack([[0, 1, 0], [0, 0, -1], [-1, 0, 0]])
    base_T_marker[:3, 3] = p_base
    T_cm = np.linalg.inv(CAM.base_T_camera) @ base_T_marker
    assert project_points(CAM.K, T_cm, np.zeros((1, 3)))[0, 1] < CAM.height
    img = render_markers(
        CAM.K, CAM.width, CAM.height, [SyntheticMarker(5, SIZE, T_cm)], noise_std=1.0, seed=4
    )
    (d,) = MarkerDetector(CAM, SIZE, allowed_ids={5}).detect(img)
    T_wm = marker_in_world(d, CAM, base)
    np.testing.assert_allclose(T_wm[:3, 3], [1.3, -0.35, -0.03], atol=2e-3)
    np.testing.assert_allclose(T_wm[:3, 2], [-1.0, 0.0, 0.0], atol=0.05)


def test_camera_info_type() -> None:
    assert isinstance(CAM, CameraInfo)
