"""ArUco accuracy on the MuJoCo camera, against the simulator's ground truth.

The issue's requirement: marker position within 1 cm at 0.5-1.5 m, over a sweep of
positions and view angles. A mission box (:data:`DEFAULT_BOX_SIZE`, marker
:data:`DEFAULT_MARKER_SIZE` on its ``-x`` face) stands on the floor with the centre of its
marker face 0.5, 0.75, 1.0, 1.25 and 1.5 m (horizontally) from the camera, in directions
up to 20 deg left and right of the optical axis, yawed up to 40 deg either way. Each
image is rendered with :meth:`MujocoSim.camera_image`, the marker detected, put in the
world with :func:`marker_in_world` and the true base pose, and compared with the centre
of the box face that carries it (from :meth:`MujocoSim.object_pose` and the box size).

A second box with another id (the distractor) is in every image; the detector, allowed
only the target's id, must ignore it.

To keep the test fast one simulator is built and the boxes are moved between images by
writing their free joints (the physics is never stepped, so nothing moves on its own).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import pytest

from taskprio.perception import (
    DEFAULT_BOX_SIZE,
    DEFAULT_MARKER_SIZE,
    DEFAULT_QUIET_ZONE,
    MarkerDetector,
    marker_in_world,
    world_T_base,
)
from taskprio.perception.camera import project_points
from taskprio.sim.world import Box, World

# taskprio.sim.mujoco chooses the GL backend, so it must be imported before mujoco.
mujoco_sim = pytest.importorskip("taskprio.sim.mujoco")
mujoco = pytest.importorskip("mujoco")
MujocoSim = mujoco_sim.MujocoSim
frames = mujoco_sim.frames

TARGET_ID, DISTRACTOR_ID = 3, 9
DISTANCES = (0.5, 0.75, 1.0, 1.25, 1.5)
#: Direction of the marker centre from the camera, deg (positive: to the robot's right).
AZIMUTHS = (-20.0, -10.0, 0.0, 10.0, 20.0)
#: Box yaw, deg (0: the marker face looks straight back at the robot).
YAWS = (-40.0, -30.0, -15.0, 0.0, 15.0, 30.0, 40.0)
LIMIT = 0.01  # m


@dataclass(frozen=True)
class Case:
    distance: float
    azimuth_deg: float
    yaw_deg: float
    found_ids: tuple[int, ...]
    ignored_ids: tuple[int, ...]
    error: np.ndarray | None  # detected - true marker centre, world NED, m
    angle_error_deg: float | None  # between the detected and true marker axes


def _place(sim: MujocoSim, name: str, position_ned: np.ndarray, yaw_ned: float) -> None:
    """Put box ``name`` at ``position_ned`` (centre, m), yawed ``yaw_ned`` (rad)."""
    adr = int(sim.model.jnt_qposadr[sim.model.joint(f"{name}_free").id])
    sim.data.qpos[adr : adr + 3] = frames.ned_to_mj(position_ned)
    sim.data.qpos[adr + 3 : adr + 7] = frames.quat_yaw_mj(frames.yaw_ned_to_mj(yaw_ned))
    mujoco.mj_forward(sim.model, sim.data)


def _box_centre_for_face(face_xy: np.ndarray, yaw: float) -> np.ndarray:
    """Centre (NED, m) of a box on the floor whose ``-x`` face centre is above ``face_xy``."""
    sx, _, sz = DEFAULT_BOX_SIZE
    c = face_xy + 0.5 * sx * np.array([math.cos(yaw), math.sin(yaw)])
    return np.array([c[0], c[1], -0.5 * sz])


def _true_marker_pose(sim: MujocoSim, name: str) -> np.ndarray:
    """4 x 4 world pose of the marker on the ``-x`` face of box ``name``, in the detector's
    marker frame (origin at the face centre, x along box +y, y up = box -z, z out of the
    face = box -x)."""
    T_box = sim.object_pose(name)
    M = np.eye(4)
    M[:3, :3] = T_box[:3, :3] @ np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    M[:3, 3] = T_box[:3, :3] @ np.array([-0.5 * DEFAULT_BOX_SIZE[0], 0.0, 0.0]) + T_box[:3, 3]
    return M


def _boxes() -> tuple[Box, Box]:
    kw = {"size": DEFAULT_BOX_SIZE, "marker_size": DEFAULT_MARKER_SIZE, "marker_faces": ("-x",)}
    return (
        Box.on_floor("target", 1.0, 0.0, marker_id=TARGET_ID, **kw),
        Box.on_floor("distractor", 1.0, 0.5, marker_id=DISTRACTOR_ID, **kw),
    )


@pytest.fixture(scope="module")
def sweep() -> list[Case]:
    sim = MujocoSim(World(boxes=_boxes()))
    cam = sim.camera_info()
    det = MarkerDetector(
        cam, DEFAULT_MARKER_SIZE, allowed_ids=[TARGET_ID], quiet_zone=DEFAULT_QUIET_ZONE
    )
    cam_xy = cam.base_T_camera[:2, 3]  # the base sits at the origin, heading north
    cases: list[Case] = []
    try:
        for dist, az, yaw in itertools.product(DISTANCES, AZIMUTHS, YAWS):
            a, y = math.radians(az), math.radians(yaw)
            face = cam_xy + dist * np.array([math.cos(a), math.sin(a)])
            _place(sim, "target", _box_centre_for_face(face, y), y)
            # The distractor 1 m away, 20 deg to the other side (never hiding the target).
            ad = math.radians(20.0 if az <= 0 else -20.0)
            _place(sim, "distractor", _box_centre_for_face(cam_xy + np.array(
                [math.cos(ad), math.sin(ad)]), 0.0), 0.0)
            found = det.detect(sim.camera_image())
            error = angle = None
            if [d.marker_id for d in found] == [TARGET_ID]:
                T_det = marker_in_world(found[0], cam, sim.ground_truth_pose())
                T_true = _true_marker_pose(sim, "target")
                error = T_det[:3, 3] - T_true[:3, 3]
                R = T_true[:3, :3].T @ T_det[:3, :3]
                angle = math.degrees(math.acos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)))
            cases.append(
                Case(dist, az, yaw, tuple(d.marker_id for d in found),
                     tuple(det.last_ignored_ids), error, angle)
            )
    finally:
        sim.close()
    return cases


def test_marker_position_within_1cm_at_0_5_to_1_5_m(sweep: list[Case]) -> None:
    missed = [(c.distance, c.azimuth_deg, c.yaw_deg, c.found_ids) for c in sweep if c.error is None]
    assert not missed, f"target not detected (alone) in {missed}"
    print(f"\nbox {DEFAULT_BOX_SIZE} m, marker {DEFAULT_MARKER_SIZE} m; "
          f"{len(AZIMUTHS)} azimuths x {len(YAWS)} yaws per distance")
    print(" dist m | mean mm | max mm | max |dx| | max |dy| | max |dz| mm | max angle deg")
    for dist in DISTANCES:
        errs = np.array([c.error for c in sweep if c.distance == dist])
        angles = [c.angle_error_deg for c in sweep if c.distance == dist]
        norm = np.linalg.norm(errs, axis=1) * 1000
        ax = np.abs(errs).max(axis=0) * 1000
        print(f"  {dist:5.2f} | {norm.mean():7.2f} | {norm.max():6.2f} | {ax[0]:8.2f} | "
              f"{ax[1]:8.2f} | {ax[2]:11.2f} | {max(angles):6.2f}")
    worst = max(sweep, key=lambda c: float(np.linalg.norm(c.error)))
    err = float(np.linalg.norm(worst.error))
    assert err < LIMIT, (
        f"{err * 1000:.1f} mm at {worst.distance} m, azimuth {worst.azimuth_deg} deg, "
        f"yaw {worst.yaw_deg} deg"
    )


def test_distractor_with_another_id_is_ignored(sweep: list[Case]) -> None:
    assert all(c.ignored_ids == (DISTRACTOR_ID,) for c in sweep)
    assert all(c.found_ids == (TARGET_ID,) for c in sweep)


def test_detector_without_allowed_ids_reports_both_boxes() -> None:
    target, distractor = _boxes()
    with MujocoSim(World(boxes=(target, distractor))) as sim:
        cam = sim.camera_info()
        cam_xy = cam.base_T_camera[:2, 3]
        for name, d, az, yaw in (("target", 0.8, -12.0, 25.0), ("distractor", 1.2, 14.0, -30.0)):
            a, y = math.radians(az), math.radians(yaw)
            face = cam_xy + d * np.array([math.cos(a), math.sin(a)])
            _place(sim, name, _box_centre_for_face(face, y), y)
        det = MarkerDetector(cam, DEFAULT_MARKER_SIZE, quiet_zone=DEFAULT_QUIET_ZONE)
        found = det.detect(sim.camera_image())
        assert [f.marker_id for f in found] == [TARGET_ID, DISTRACTOR_ID]
        assert det.last_ignored_ids == []
        for f, name in zip(found, ("target", "distractor"), strict=True):
            p = marker_in_world(f, cam, sim.ground_truth_pose())[:3, 3]
            np.testing.assert_allclose(p, _true_marker_pose(sim, name)[:3, 3], atol=LIMIT)


@pytest.mark.parametrize("distance", [0.3, 0.5, 1.0, 1.5])
@pytest.mark.parametrize("azimuth_deg", [-15.0, 0.0, 15.0])
def test_camera_mount_sees_the_whole_box_face(distance: float, azimuth_deg: float) -> None:
    """The camera's mounting (params.camera_x, camera_height, camera_pitch) keeps the
    whole marker face of a 0.12 m tall box in the image, with a margin, from 0.3 m on
    (up to 15 deg off axis; the sweep's 20 deg keeps the marker, not the whole face, in)."""
    sim = MujocoSim(World(), render=False)
    cam = sim.camera_info()
    a = math.radians(azimuth_deg)
    face = cam.base_T_camera[:2, 3] + distance * np.array([math.cos(a), math.sin(a)])
    _, sy, sz = DEFAULT_BOX_SIZE
    # Corners of the face, turned to face the camera (its widest look).
    t = np.array([-math.sin(a), math.cos(a)])
    corners = [
        np.r_[face + s * 0.5 * sy * t, z] for s in (-1.0, 1.0) for z in (0.0, -sz)
    ]
    cam_T_world = np.linalg.inv(world_T_base(sim.ground_truth_pose()) @ cam.base_T_camera)
    uv = project_points(cam.K, cam_T_world, np.array(corners))
    margin = 10.0  # px
    assert np.all(uv[:, 0] > margin) and np.all(uv[:, 0] < cam.width - 1 - margin), uv
    assert np.all(uv[:, 1] > margin) and np.all(uv[:, 1] < cam.height - 1 - margin), uv
