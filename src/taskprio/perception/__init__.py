"""Perception: ArUco markers (images, detection, poses) and the colour camera's model.

* :mod:`taskprio.perception.camera`: intrinsics and mounting of the project's camera,
  frame conventions, ``world_T_base``.
* :mod:`taskprio.perception.aruco`: :class:`MarkerDetector` and the frame chain
  (:func:`marker_in_base`, :func:`marker_in_world`).
* :mod:`taskprio.perception.defaults`: box and marker dimensions of the missions.
* :mod:`taskprio.perception.markers`: marker images shared with the simulator.
* :mod:`taskprio.perception.synthetic`: a small renderer of markers for tests.
"""

from taskprio.perception.aruco import (
    MarkerDetection,
    MarkerDetector,
    marker_in_base,
    marker_in_world,
)
from taskprio.perception.camera import (
    base_T_camera_from_params,
    camera_info_from_params,
    intrinsics_from_fovy,
    world_T_base,
)
from taskprio.perception.defaults import (
    DEFAULT_BOX_SIZE,
    DEFAULT_MARKER_SIZE,
    DEFAULT_QUIET_ZONE,
)
from taskprio.perception.markers import MARKER_DICTIONARY, aruco_dictionary, marker_image

__all__ = [
    "DEFAULT_BOX_SIZE",
    "DEFAULT_MARKER_SIZE",
    "DEFAULT_QUIET_ZONE",
    "MARKER_DICTIONARY",
    "MarkerDetection",
    "MarkerDetector",
    "aruco_dictionary",
    "base_T_camera_from_params",
    "camera_info_from_params",
    "intrinsics_from_fovy",
    "marker_image",
    "marker_in_base",
    "marker_in_world",
    "world_T_base",
]
