"""A small synthetic renderer of ArUco markers, for tests with exact ground truth.

A marker is a planar square in its own frame ``M`` (OpenCV's ``SOLVEPNP_IPPE_SQUARE``
convention, the one :class:`taskprio.perception.aruco.MarkerDetector` reports): origin at
the centre of the black square, x to the right of the printed pattern, y up the pattern,
z out of the printed face (towards a camera that sees it). Its four corners, in the
order ArUco reports them (top-left, top-right, bottom-right, bottom-left of the pattern),
are ``(-s/2, s/2, 0), (s/2, s/2, 0), (s/2, -s/2, 0), (-s/2, -s/2, 0)``.

The renderer projects the marker texture (:func:`taskprio.perception.markers.marker_image`
with a white quiet zone) through the ideal pinhole ``K`` with ``cv2.warpPerspective``, at
``supersample`` times the resolution, then averages down (anti-aliasing). Pixel
coordinates follow OpenCV: integer coordinates are pixel centres.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from taskprio.perception.camera import project_points
from taskprio.perception.markers import MARKER_DICTIONARY, aruco_dictionary, marker_image

__all__ = [
    "SyntheticMarker",
    "facing_pose",
    "marker_corners_px",
    "marker_object_points",
    "render_markers",
]

#: Texture pixels per marker cell (the texture is resampled by the warp).
_CELL_PIXELS = 32


def marker_object_points(size: float) -> np.ndarray:
    """The four corners (4 x 3, m) of a marker of side ``size`` in its own frame ``M``, in
    ArUco's corner order (see the module docstring)."""
    h = 0.5 * float(size)
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def marker_corners_px(K: np.ndarray, size: float, camera_T_marker: np.ndarray) -> np.ndarray:
    """True pixel positions (4 x 2) of the corners of a marker of side ``size`` (m) at pose
    ``camera_T_marker`` (optical frame), in ArUco's corner order."""
    return project_points(K, camera_T_marker, marker_object_points(size))


@dataclass(frozen=True)
class SyntheticMarker:
    """One marker to draw.

    Attributes:
        marker_id: id in the dictionary.
        size: side of the black square, m.
        camera_T_marker: 4 x 4 pose of the marker frame ``M`` in the optical frame, m.
        quiet_zone: width of the white border on each side, as a fraction of ``size``.
    """

    marker_id: int
    size: float
    camera_T_marker: np.ndarray
    quiet_zone: float = 0.25


def facing_pose(
    position: Sequence[float],
    tilt_deg: float = 0.0,
    tilt_axis_deg: float = 0.0,
    roll_deg: float = 0.0,
) -> np.ndarray:
    """A ``camera_T_marker`` (4 x 4) with the marker centre at ``position`` (optical frame,
    m) and its face turned towards the camera, then tilted.

    Without tilt the marker's z axis points straight at the camera centre (along the line
    of sight) and its y axis is as close to image-up as possible. ``roll_deg`` turns the
    pattern about its own z axis; ``tilt_deg`` then turns the face away from the line of
    sight about an in-plane axis at ``tilt_axis_deg`` from the marker's x axis, so the
    angle between the marker normal and the line of sight is exactly ``tilt_deg``.
    """
    p = np.asarray(position, dtype=float).reshape(3)
    z = -p / np.linalg.norm(p)  # towards the camera
    up = np.array([0.0, -1.0, 0.0])  # image up in the optical frame
    x = np.cross(up, z)
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("position is along the image vertical; choose another")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.column_stack([x, y, z])
    R = R @ _rot_z(math.radians(roll_deg))
    a = math.radians(tilt_axis_deg)
    axis = np.array([math.cos(a), math.sin(a), 0.0])
    R = R @ _axis_angle(axis, math.radians(tilt_deg))
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def render_markers(
    K: np.ndarray,
    width: int,
    height: int,
    markers: Sequence[SyntheticMarker],
    *,
    background: int = 128,
    supersample: int = 8,
    blur_sigma: float = 0.0,
    noise_std: float = 0.0,
    seed: int | None = None,
    rgb: bool = True,
    dictionary: str = MARKER_DICTIONARY,
) -> np.ndarray:
    """Render ``markers`` on a uniform grey ``background`` (0-255).

    Args:
        K: 3 x 3 intrinsics (px), OpenCV convention.
        width, height: image size, px.
        markers: the markers, drawn in order (later ones cover earlier ones).
        supersample: render at this many times the resolution and average down (>= 1).
        blur_sigma: Gaussian blur after downsampling, px (0: none).
        noise_std: standard deviation of additive Gaussian noise, grey levels (0: none).
        seed: seed of the noise generator.
        rgb: return ``height x width x 3`` (RGB, grey colours) instead of ``height x width``.

    Returns:
        uint8 image. Raises ValueError if a marker is not wholly in front of the camera.
    """
    s = int(supersample)
    if s < 1:
        raise ValueError(f"supersample must be >= 1, got {supersample}")
    K = np.asarray(K, dtype=float)
    img = np.full((int(height), int(width)), float(background), dtype=np.float32)
    cells = aruco_dictionary(dictionary).markerSize + 2
    for m in markers:
        n = cells * _CELL_PIXELS  # texture pixels across the black square
        b = round(m.quiet_zone * n)
        tex = marker_image(m.marker_id, pixels=n, white_border=b, dictionary=dictionary)
        tex = tex.astype(np.float32)
        # Texture pixel (u, v) -> marker plane (X, Y): pixel edges at -0.5 .. n + 2b - 0.5,
        # the black square spans texture coordinates b - 0.5 .. b + n - 0.5.
        k = m.size / n
        A = np.array(
            [
                [k, 0.0, k * (0.5 - b) - m.size / 2.0],
                [0.0, -k, m.size / 2.0 - k * (0.5 - b)],
                [0.0, 0.0, 1.0],
            ]
        )
        T = np.asarray(m.camera_T_marker, dtype=float)
        # The whole textured square (with its quiet zone) must be in front of the camera.
        half = m.size / 2.0 + b * k
        outline = np.array([[-half, half, 0], [half, half, 0], [half, -half, 0], [-half, -half, 0]])
        uv = project_points(K, T, outline)
        # Render only the marker's bounding box, at s times the resolution.
        u0 = max(int(np.floor(uv[:, 0].min())) - 1, 0)
        v0 = max(int(np.floor(uv[:, 1].min())) - 1, 0)
        u1 = min(int(np.ceil(uv[:, 0].max())) + 1, int(width) - 1)
        v1 = min(int(np.ceil(uv[:, 1].max())) + 1, int(height) - 1)
        if u1 < u0 or v1 < v0:
            continue  # wholly outside the image
        pw, ph = u1 - u0 + 1, v1 - v0 + 1
        # Output pixel centre (u, v) is at (s*(u-u0) + (s-1)/2, ...) in the patch.
        S = np.array(
            [[s, 0.0, (s - 1) / 2.0 - s * u0], [0.0, s, (s - 1) / 2.0 - s * v0], [0.0, 0.0, 1.0]]
        )
        H = S @ K @ np.column_stack([T[:3, 0], T[:3, 1], T[:3, 3]]) @ A
        size_hi = (pw * s, ph * s)
        warp = {
            "flags": cv2.INTER_LINEAR,
            "borderMode": cv2.BORDER_CONSTANT,
            "borderValue": 0,
        }
        warped = cv2.warpPerspective(tex, H, size_hi, **warp)
        mask = cv2.warpPerspective(np.ones_like(tex), H, size_hi, **warp)
        if s > 1:
            warped = cv2.resize(warped, (pw, ph), interpolation=cv2.INTER_AREA)
            mask = cv2.resize(mask, (pw, ph), interpolation=cv2.INTER_AREA)
        # Premultiplied compositing (the warped texture is already weighted by coverage).
        patch = img[v0 : v1 + 1, u0 : u1 + 1]
        img[v0 : v1 + 1, u0 : u1 + 1] = patch * (1.0 - mask) + warped
    if blur_sigma > 0:
        img = cv2.GaussianBlur(img, (0, 0), float(blur_sigma))
    if noise_std > 0:
        rng = np.random.default_rng(seed)
        img = img + rng.normal(0.0, float(noise_std), img.shape).astype(np.float32)
    out = np.clip(np.rint(img), 0, 255).astype(np.uint8)
    if rgb:
        out = np.repeat(out[:, :, None], 3, axis=2)
    return out


def _rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    rvec = np.asarray(axis, dtype=float) * angle
    R, _ = cv2.Rodrigues(rvec)
    return R
