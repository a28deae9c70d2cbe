"""A synthetic colour camera for the kinematic simulator: the ArUco markers on the boxes,
drawn where the robot's camera would see them, on a grey background.

Only markers are drawn (no walls or floor), with the exact pinhole model of
:func:`taskprio.perception.camera.camera_info_from_params`. A marker is drawn when its face
points towards the camera (less than ``max_view_angle`` off the line of sight), its whole
square lies in front of the camera within ``max_range``, and the straight line from the
camera to its centre crosses no wall, post or other box (2-D test in the floor plane).
Nearer markers are drawn over farther ones. So the same detector code runs on these images
as on MuJoCo's renders, quickly and without a GPU.

Frames: world NED; marker frame ``M`` as in :mod:`taskprio.perception.synthetic` (z out
of the printed face, y up the pattern).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from taskprio.interface import CameraInfo
from taskprio.perception.camera import world_T_base
from taskprio.perception.synthetic import SyntheticMarker, render_markers

__all__ = ["MarkerFace", "box_marker_faces", "render_camera"]

#: Outward normal of each face in the box frame.
_NORMALS = {"+x": (1.0, 0.0, 0.0), "-x": (-1.0, 0.0, 0.0), "+y": (0.0, 1.0, 0.0),
            "-y": (0.0, -1.0, 0.0), "top": (0.0, 0.0, -1.0)}


class MarkerFace:
    """One marker on one face: id, side (m) and its world pose ``world_T_marker``."""

    def __init__(self, marker_id: int, size: float, world_T_marker: np.ndarray,
                 owner: str) -> None:
        self.marker_id = int(marker_id)
        self.size = float(size)
        self.world_T_marker = world_T_marker
        self.owner = owner


def box_marker_faces(name: str, centre: np.ndarray, half: np.ndarray, yaw: float,
                     marker_id: int, marker_size: float,
                     faces: Sequence[str]) -> list[MarkerFace]:
    """The world poses of the markers on a box's ``faces`` (centre, half extents, yaw)."""
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    out = []
    for face in faces:
        n_box = np.array(_NORMALS[face])
        normal = rot @ n_box
        centre_face = np.asarray(centre) + rot @ (n_box * np.asarray(half))
        z = normal
        # Pattern "up": world up (-z NED) on side faces, the box's +x on the top face.
        up = np.array([0.0, 0.0, -1.0]) if face != "top" else rot @ np.array([1.0, 0.0, 0.0])
        x = np.cross(up, z)
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, y, z])
        T[:3, 3] = centre_face
        out.append(MarkerFace(marker_id, marker_size, T, name))
    return out


def render_camera(
    camera: CameraInfo,
    base_pose: np.ndarray,
    faces: Sequence[MarkerFace],
    occluded: Callable[[np.ndarray, np.ndarray, str], bool],
    max_range: float = 4.0,
    max_view_angle_deg: float = 75.0,
) -> np.ndarray:
    """The camera image (``height x width x 3`` uint8) of the robot at ``base_pose``.

    Args:
        camera: intrinsics and mounting.
        base_pose: true base pose ``(x, y, theta)`` in the world.
        faces: every marker in the world.
        occluded: ``occluded(camera_xy, marker_xy, owner)``: whether something other than
            the box ``owner`` blocks the line of sight in the floor plane.
        max_range: markers farther than this are not drawn, m.
        max_view_angle_deg: markers seen more obliquely are not drawn.
    """
    world_T_camera = world_T_base(base_pose) @ camera.base_T_camera
    camera_T_world = np.linalg.inv(world_T_camera)
    cam = world_T_camera[:3, 3]
    cos_max = math.cos(math.radians(max_view_angle_deg))
    visible: list[tuple[float, SyntheticMarker]] = []
    for f in faces:
        T = camera_T_world @ f.world_T_marker
        to_cam = cam - f.world_T_marker[:3, 3]
        dist = float(np.linalg.norm(to_cam))
        if dist > max_range or dist < 1e-6:
            continue
        if float(f.world_T_marker[:3, 2] @ to_cam) / dist < cos_max:
            continue
        h = 0.75 * f.size  # the square with its white quiet zone
        corners = np.array([[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0]], dtype=float)
        if np.any((corners @ T[:3, :3].T + T[:3, 3])[:, 2] <= 0.05):
            continue
        if occluded(cam[:2], f.world_T_marker[:2, 3], f.owner):
            continue
        visible.append((dist, SyntheticMarker(f.marker_id, f.size, T)))
    visible.sort(key=lambda item: -item[0])
    return render_markers(camera.K, camera.width, camera.height, [m for _, m in visible],
                          background=128, supersample=4)
