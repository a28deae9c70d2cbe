"""The colour camera of the Turtlebot: intrinsics, mounting and the frame chain.

Conventions (used by the detector, the synthetic renderer and the MuJoCo simulator):

* **Optical frame** ``C`` (OpenCV): origin at the centre of projection, x right in the
  image, y down in the image, z forward along the optical axis. A point ``p_C`` projects to
  pixel ``(u, v) = (K @ p_C)[:2] / p_C[2]``.
* **Pixel coordinates** (OpenCV): integer ``(u, v)`` is the *centre* of pixel column ``u``,
  row ``v``; the image spans ``[-0.5, width - 0.5] x [-0.5, height - 0.5]``. The principal
  point of the project's ideal camera is therefore the image centre
  ``cx = (width - 1) / 2``, ``cy = (height - 1) / 2`` (319.5, 239.5 for 640 x 480). This is
  also where MuJoCo's camera puts its optical axis (the centre of the image rectangle).
* **Focal length** from the vertical field of view (as MuJoCo's ``fovy``):
  ``fy = (height / 2) / tan(fovy / 2)``, square pixels ``fx = fy``. 640 x 480 at 42 deg
  gives ``fx = fy = 625.2`` px (and a horizontal field of view of about 54 deg).
* **Base frame** ``R``: at the centre of the Kobuki on the floor, x forward, y right,
  z **down** (NED-like). At zero pitch the optical z axis is base x, optical x is base y and
  optical y is base z. The camera is pitched *down* by ``camera_pitch`` (rad), i.e. its
  optical axis points ``(cos p, 0, sin p)`` in ``R`` (positive z = towards the floor).
  Its centre sits at ``(camera_x, 0, -camera_height)`` in ``R``.
* **World frame** ``W``: NED; the base pose ``(x, y, theta)`` puts ``R`` at ``(x, y, 0)``
  yawed by ``theta`` about the world z axis (down, so positive theta turns north to east).

The MuJoCo camera looks along its own -z with y up; its frame is the optical frame
rotated by pi about x (``R_mujoco = R_optical @ diag(1, -1, -1)``), and MuJoCo's rendered
image has row 0 at the bottom (flip it with ``image[::-1]``).
"""

from __future__ import annotations

import math

import numpy as np

from taskprio.interface import CameraInfo
from taskprio.robots.params import TURTLEBOT, TurtlebotParams

__all__ = [
    "base_T_camera_from_params",
    "camera_info_from_params",
    "intrinsics_from_fovy",
    "project_points",
    "world_T_base",
]


def intrinsics_from_fovy(width: int, height: int, fovy_deg: float) -> np.ndarray:
    """3 x 3 pinhole matrix ``K`` (px) for an ideal camera of ``width x height`` pixels and a
    vertical field of view of ``fovy_deg`` degrees: ``fx = fy = (height/2) / tan(fovy/2)``,
    principal point at the image centre ``((width-1)/2, (height-1)/2)`` (OpenCV pixel
    centres)."""
    if width <= 0 or height <= 0:
        raise ValueError(f"image size must be positive, got {width} x {height}")
    if not 0.0 < fovy_deg < 180.0:
        raise ValueError(f"fovy_deg must be in (0, 180), got {fovy_deg}")
    f = 0.5 * height / math.tan(math.radians(fovy_deg) / 2.0)
    return np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]])


def base_T_camera_from_params(params: TurtlebotParams = TURTLEBOT) -> np.ndarray:
    """4 x 4 pose of the optical frame ``C`` in the base frame ``R`` (m), from
    ``params.camera_x`` (forward, m), ``params.camera_height`` (above the floor, m, so
    ``z = -camera_height``) and ``params.camera_pitch`` (down, rad)."""
    p = float(params.camera_pitch)
    c, s = math.cos(p), math.sin(p)
    # Columns: optical x, y, z axes expressed in R (x forward, y right, z down).
    x_c = np.array([0.0, 1.0, 0.0])  # image right = base right
    y_c = np.array([-s, 0.0, c])  # image down = base down, tilted back by the pitch
    z_c = np.array([c, 0.0, s])  # optical axis: forward and down
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x_c, y_c, z_c])
    T[:3, 3] = [params.camera_x, 0.0, -params.camera_height]
    return T


def camera_info_from_params(params: TurtlebotParams = TURTLEBOT) -> CameraInfo:
    """The project's ideal colour camera: size ``params.camera_width x
    params.camera_height_px``, ``params.camera_fovy_deg`` vertical field of view, no
    distortion, mounted as :func:`base_T_camera_from_params`. See the module docstring for
    every convention."""
    K = intrinsics_from_fovy(params.camera_width, params.camera_height_px, params.camera_fovy_deg)
    return CameraInfo(
        width=int(params.camera_width),
        height=int(params.camera_height_px),
        K=K,
        dist=np.zeros(5),
        base_T_camera=base_T_camera_from_params(params),
    )


def world_T_base(base_pose_xytheta: object) -> np.ndarray:
    """4 x 4 pose of the base frame ``R`` in the world frame (NED) for the base pose
    ``(x, y, theta)`` (m, m, rad; theta about the world z axis, down). The base origin is on
    the floor, ``z = 0``."""
    pose = np.asarray(base_pose_xytheta, dtype=float).reshape(-1)
    if pose.shape != (3,) or not np.all(np.isfinite(pose)):
        raise ValueError(
            f"base pose must be 3 finite numbers (x, y, theta), got {base_pose_xytheta!r}"
        )
    x, y, theta = pose
    c, s = math.cos(theta), math.sin(theta)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = [x, y, 0.0]
    return T


def project_points(K: np.ndarray, camera_T_points: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Pixel coordinates (N x 2, OpenCV pixel centres) of ``points`` (N x 3, m, given in a
    frame whose pose in the optical frame is ``camera_T_points``), ideal pinhole ``K``.
    Raises ValueError if a point is not in front of the camera."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    T = np.asarray(camera_T_points, dtype=float)
    p_c = pts @ T[:3, :3].T + T[:3, 3]
    if np.any(p_c[:, 2] <= 1e-9):
        raise ValueError("a point is behind the camera (optical z <= 0)")
    uvw = p_c @ np.asarray(K, dtype=float).T
    return uvw[:, :2] / uvw[:, 2:3]
