"""ArUco marker images, shared by the simulator (textures) and the detector."""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["MARKER_DICTIONARY", "aruco_dictionary", "marker_image"]

#: The ArUco dictionary of every marker in taskprio's worlds (OpenCV name).
MARKER_DICTIONARY = "DICT_4X4_50"


def aruco_dictionary(name: str = MARKER_DICTIONARY) -> cv2.aruco.Dictionary:
    """The OpenCV predefined dictionary called ``name`` (e.g. ``"DICT_4X4_50"``)."""
    try:
        code = getattr(cv2.aruco, name)
    except AttributeError as exc:
        raise ValueError(f"unknown ArUco dictionary {name!r}") from exc
    return cv2.aruco.getPredefinedDictionary(code)


def marker_image(
    marker_id: int, pixels: int = 240, white_border: int = 0, dictionary: str = MARKER_DICTIONARY
) -> np.ndarray:
    """Grey image (uint8) of marker ``marker_id``: ``pixels`` wide black square with its
    bit pattern, surrounded by ``white_border`` pixels of white on each side."""
    d = aruco_dictionary(dictionary)
    n = d.bytesList.shape[0]
    if not 0 <= marker_id < n:
        raise ValueError(f"marker id {marker_id} is not in {dictionary} (ids 0..{n - 1})")
    img = cv2.aruco.generateImageMarker(d, int(marker_id), int(pixels))
    if white_border:
        img = cv2.copyMakeBorder(
            img,
            white_border,
            white_border,
            white_border,
            white_border,
            cv2.BORDER_CONSTANT,
            value=255,
        )
    return img
