"""ArUco marker detection and pose estimation with OpenCV (no contrib needed).

:class:`MarkerDetector` finds markers with ``cv2.aruco.ArucoDetector`` (sub-pixel corner
refinement) and estimates each marker's pose with ``cv2.solvePnP(...,
SOLVEPNP_IPPE_SQUARE)`` using the camera intrinsics.

Frames (see :mod:`taskprio.perception.camera` for the camera conventions):

* optical frame ``C``: x right, y down, z forward (OpenCV).
* marker frame ``M`` (OpenCV's IPPE_SQUARE convention): origin at the centre of the black
  square, x to the right of the printed pattern, y up the pattern, z out of the printed
  face, towards the camera that sees it. Corners in ArUco's order (top-left, top-right,
  bottom-right, bottom-left of the pattern) are ``(-s/2, s/2, 0), (s/2, s/2, 0),
  (s/2, -s/2, 0), (-s/2, -s/2, 0)``.
* base frame ``R`` and world frame ``W``: NED-like, z down.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import cv2
import numpy as np

from taskprio.interface import CameraInfo
from taskprio.perception.camera import world_T_base
from taskprio.perception.markers import MARKER_DICTIONARY, aruco_dictionary

__all__ = [
    "MarkerDetection",
    "MarkerDetector",
    "detector_parameters",
    "marker_in_base",
    "marker_in_world",
    "refine_corners_by_edges",
]


@dataclass(frozen=True)
class MarkerDetection:
    """One detected marker.

    Attributes:
        marker_id: id in the dictionary.
        corners: 4 x 2 pixel positions (OpenCV pixel centres) of the corners of the black
            square, in ArUco's order (top-left, top-right, bottom-right, bottom-left of the
            pattern).
        camera_T_marker: 4 x 4 pose of the marker frame ``M`` in the optical frame ``C``, m.
        position_camera: (3,) centre of the marker in the optical frame, m.
        distance: distance from the camera centre to the marker centre, m.
        reprojection_error_px: RMS distance between the detected corners and the corners
            reprojected with the estimated pose, px.
    """

    marker_id: int
    corners: np.ndarray
    camera_T_marker: np.ndarray
    position_camera: np.ndarray
    distance: float
    reprojection_error_px: float


def detector_parameters() -> cv2.aruco.DetectorParameters:
    """The ``cv2.aruco`` detector parameters taskprio uses: sub-pixel corner refinement.

    Measured on the synthetic sweep of ``tests/perception/test_aruco.py`` (5 cm marker,
    0.5-1.5 m, up to 45 deg of tilt): ``CORNER_REFINE_SUBPIX`` with a window of half a cell
    (``relativeCornerRefinmentWinSize = 0.5``) gave corners within about 0.35 px (1.0 m) to
    1.2 px (1.5 m), ``CORNER_REFINE_APRILTAG`` was slightly better on average but missed
    some markers, and both leave ``cv2.cornerSubPix``'s inward bias (about 0.15 px). So
    SUBPIX gives the initial corners and :func:`refine_corners_by_edges` the final ones.
    """
    p = cv2.aruco.DetectorParameters()
    p.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    p.cornerRefinementWinSize = 5
    p.relativeCornerRefinmentWinSize = 0.5
    p.cornerRefinementMaxIterations = 100
    p.cornerRefinementMinAccuracy = 0.001
    return p


class MarkerDetector:
    """Detects ArUco markers of one size and estimates their poses in the optical frame.

    Args:
        camera: intrinsics (``K``, ``dist``), image size and mounting of the camera.
        marker_size: side of the black marker square, m.
        allowed_ids: ids to report (``None``: every id of the dictionary). Others are
            dropped and listed in :attr:`last_ignored_ids`.
        dictionary: OpenCV name of the ArUco dictionary.
        edge_refinement: refine ArUco's corners with :func:`refine_corners_by_edges`
            (much more accurate for small, far markers; done only when ``camera.dist`` is
            all zeros, since it fits straight edges).
        quiet_zone: white margin around each black square that the scene guarantees, as
            a fraction of ``marker_size`` (0.1: a 5 cm marker on a 6 cm box face).

    Accuracy (synthetic, anti-aliased, 640 x 480 at 42 deg, 5 cm marker, tilt <= 45 deg,
    off-centre, see ``tests/perception/test_aruco.py``): largest position error about
    0.1 mm at 0.5 m, 0.5-1.2 mm at 1 m, 2-6 mm at 1.25 m; at 1.5 m 2.7 mm with a wide white
    margin (quiet_zone 0.25) but about 14 mm with a 6 cm box's narrow one (0.1), and 11 mm
    with a 0.7 px Gaussian blur. ArUco's corners alone (``edge_refinement=False``) are
    several times worse (tens of mm at 1.5 m).
    """

    def __init__(
        self,
        camera: CameraInfo,
        marker_size: float,
        allowed_ids: Iterable[int] | None = None,
        dictionary: str = MARKER_DICTIONARY,
        edge_refinement: bool = True,
        quiet_zone: float = 0.1,
    ) -> None:
        if not (np.isfinite(marker_size) and marker_size > 0):
            raise ValueError(f"marker_size must be a positive length in m, got {marker_size}")
        self.camera = camera
        self.marker_size = float(marker_size)
        self.allowed_ids: frozenset[int] | None = (
            None if allowed_ids is None else frozenset(int(i) for i in allowed_ids)
        )
        self.dictionary = dictionary
        self.quiet_zone = float(quiet_zone)
        self._K = np.asarray(camera.K, dtype=np.float64).reshape(3, 3)
        self._dist = np.asarray(camera.dist, dtype=np.float64).reshape(-1)
        self.edge_refinement = bool(edge_refinement) and not np.any(self._dist)
        self._detector = cv2.aruco.ArucoDetector(
            aruco_dictionary(dictionary), detector_parameters()
        )
        self._cells = int(aruco_dictionary(dictionary).markerSize) + 2
        h = 0.5 * self.marker_size
        self._object_points = np.array(
            [[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]], dtype=np.float64
        )
        #: Ids seen in the last image but not in ``allowed_ids`` (sorted, no repeats).
        self.last_ignored_ids: list[int] = []

    def detect(self, image_rgb: np.ndarray) -> list[MarkerDetection]:
        """Markers in ``image_rgb`` (``H x W x 3`` RGB or ``H x W`` grey, uint8, the size of
        ``camera``), sorted by id, then distance. Raises ValueError for a bad image."""
        grey = self._to_grey(image_rgb)
        corners_list, ids, _ = self._detector.detectMarkers(grey)
        self.last_ignored_ids = []
        if ids is None or len(ids) == 0:
            return []
        grey_f = grey.astype(np.float32) if self.edge_refinement else grey
        ignored: set[int] = set()
        out: list[MarkerDetection] = []
        for c, marker_id in zip(corners_list, ids.reshape(-1), strict=True):
            mid = int(marker_id)
            if self.allowed_ids is not None and mid not in self.allowed_ids:
                ignored.add(mid)
                continue
            corners = np.asarray(c, dtype=np.float64).reshape(4, 2)
            if self.edge_refinement:
                corners = refine_corners_by_edges(
                    grey_f, corners, self._cells, quiet_zone=self.quiet_zone
                )
            det = self._estimate(mid, corners)
            if det is not None:
                out.append(det)
        self.last_ignored_ids = sorted(ignored)
        out.sort(key=lambda d: (d.marker_id, d.distance))
        return out

    # ------------------------------------------------------------------ helpers
    def _to_grey(self, image: object) -> np.ndarray:
        if not isinstance(image, np.ndarray):
            raise ValueError(f"image must be a numpy array, got {type(image).__name__}")
        if image.size == 0:
            raise ValueError(f"image is empty (shape {image.shape})")
        if image.dtype != np.uint8:
            raise ValueError(f"image must be uint8, got dtype {image.dtype}")
        if image.ndim == 3 and image.shape[2] == 1:
            image = image[:, :, 0]
        if image.ndim == 2:
            grey = image
        elif image.ndim == 3 and image.shape[2] in (3, 4):
            code = cv2.COLOR_RGB2GRAY if image.shape[2] == 3 else cv2.COLOR_RGBA2GRAY
            grey = cv2.cvtColor(image, code)
        else:
            raise ValueError(
                f"image must be H x W (grey) or H x W x 3 (RGB), got shape {image.shape}"
            )
        if grey.shape != (self.camera.height, self.camera.width):
            raise ValueError(
                f"image is {grey.shape[1]} x {grey.shape[0]} px but the camera is "
                f"{self.camera.width} x {self.camera.height} px"
            )
        return np.ascontiguousarray(grey)

    def _estimate(self, marker_id: int, corners: np.ndarray) -> MarkerDetection | None:
        ok, rvec, tvec = cv2.solvePnP(
            self._object_points, corners, self._K, self._dist, flags=cv2.SOLVEPNP_IPPE_SQUARE
        )
        if not ok:
            return None
        R, _ = cv2.Rodrigues(rvec)
        t = tvec.reshape(3)
        proj, _ = cv2.projectPoints(self._object_points, rvec, tvec, self._K, self._dist)
        err = float(np.sqrt(np.mean(np.sum((proj.reshape(4, 2) - corners) ** 2, axis=1))))
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = t
        return MarkerDetection(
            marker_id=marker_id,
            corners=corners,
            camera_T_marker=T,
            position_camera=t.copy(),
            distance=float(np.linalg.norm(t)),
            reprojection_error_px=err,
        )


def marker_in_base(detection: MarkerDetection, camera: CameraInfo) -> np.ndarray:
    """4 x 4 pose of the marker frame in the base frame ``R`` (x forward, y right, z down):
    ``base_T_camera @ camera_T_marker``."""
    return np.asarray(camera.base_T_camera, dtype=float) @ detection.camera_T_marker


def marker_in_world(
    detection: MarkerDetection, camera: CameraInfo, base_pose_xytheta: object
) -> np.ndarray:
    """4 x 4 pose of the marker frame in the world frame (NED):
    ``world_T_base(x, y, theta) @ base_T_camera @ camera_T_marker``. The base pose is
    ``(x, y, theta)`` in m, m, rad (theta about the world z axis, down)."""
    return world_T_base(base_pose_xytheta) @ marker_in_base(detection, camera)


def refine_corners_by_edges(
    grey: np.ndarray,
    corners: np.ndarray,
    cells: int,
    quiet_zone: float = 0.1,
    iterations: int = 3,
    max_shift_px: float = 2.0,
    max_shift_modules: float = 0.5,
) -> np.ndarray:
    """Refine the 4 corners (4 x 2, px) of a marker's black square by fitting a straight
    line to each of its outer edges and intersecting adjacent lines.

    Each edge is sampled at points along it (10-90 % of its length, away from the
    corners); at each point the grey profile across the edge, from inside the black
    border to the white quiet zone, gives the edge position by the *area* method
    ``s_edge = s_out - integral(normalised profile)``, which is unbiased for an
    area-sampled (anti-aliased) or symmetrically blurred step, unlike the 50 % crossing or
    ``cv2.cornerSubPix`` (which pulls corners about 0.15 px into the square). The profile
    reaches at most 0.8 module (cell) into the black border, so the bit pattern is never
    seen. Assumes an undistorted image (straight edges); if a corner would move more
    than ``max(max_shift_px, max_shift_modules * module)`` from its input (module: the
    mean side of the quad over ``cells``, px), or an edge has no contrast, the corners of
    the last accepted pass are returned.

    Args:
        grey: float32 grey image.
        corners: 4 x 2 corners in ArUco's order (a closed quad, either orientation).
        cells: cells across the black square (dictionary marker size + 2 border cells).
        quiet_zone: width of the white margin around the black square that the image is
            known to have, as a fraction of the marker side (0.1: a 5 cm marker on a 6 cm
            box face); the profile stays inside it.
        iterations: refinement passes (the second uses the refined edge directions).
        max_shift_px: largest accepted move of a corner, px, for small markers.
        max_shift_modules: largest accepted move of a corner in modules (cells) of the
            marker, for large ones. ArUco's corners (``CORNER_REFINE_SUBPIX``) can be 2 px
            off on the MuJoCo renders when the box's silhouette is near the corner (about
            half a module of a 7.5 cm marker at 1.25 m), so a fixed 2 px limit threw
            away good refinements there.

    Returns:
        4 x 2 refined corners, px (OpenCV pixel centres).
    """
    c0 = np.asarray(corners, dtype=np.float64).reshape(4, 2)
    cur = c0.copy()
    sides = np.linalg.norm(c0 - np.roll(c0, -1, axis=0), axis=1)
    max_shift = max(float(max_shift_px), float(max_shift_modules) * float(np.mean(sides)) / cells)
    for _ in range(max(1, int(iterations))):
        lines = []
        for k in range(4):
            opposite = (cur[(k + 2) % 4], cur[(k + 3) % 4])
            line = _edge_line(grey, cur[k], cur[(k + 1) % 4], opposite, cells, quiet_zone * cells)
            if line is None:
                return cur
            lines.append(line)
        new = np.empty_like(cur)
        for k in range(4):
            p = _intersect(lines[(k - 1) % 4], lines[k])
            if p is None:
                return cur
            new[k] = p
        if np.any(np.linalg.norm(new - c0, axis=1) > max_shift):
            return cur
        cur = new
    return cur


def _edge_line(
    grey: np.ndarray,
    p0: np.ndarray,
    p1: np.ndarray,
    opposite: tuple[np.ndarray, np.ndarray],
    cells: int,
    quiet_cells: float,
) -> tuple[np.ndarray, np.ndarray] | None:
    """(point, unit direction) of the outer edge from corner p0 to corner p1, or None.
    ``opposite`` are the other two corners of the quad (they set the inward direction and
    the depth of one cell across this edge, which differs from the cell size along it when
    the marker is seen at an angle)."""
    d = p1 - p0
    length = float(np.linalg.norm(d))
    if length < 4.0:
        return None
    t = d / length
    n = np.array([-t[1], t[0]])
    depth = np.array([np.dot(q - p0, n) for q in opposite])
    if np.all(depth > 0):
        n = -n  # outward: from the black square to the white quiet zone
        depth = -depth
    if not np.all(depth < 0):
        return None  # not a convex quad
    module_across = float(np.min(-depth)) / cells
    # Inside: 0.8 cell into the 1-cell black border (the bits start at 1 cell). Outside:
    # stop 0.2 cell short of the end of the white quiet zone (0.6 cell on a 6 cm box with a
    # 5 cm marker), at most 0.8 cell.
    l_in = float(np.clip(0.8 * module_across, 0.75, 4.0))
    out_cells = min(0.8, max(quiet_cells - 0.2, 0.3))
    l_out = float(np.clip(out_cells * module_across, 0.5, 4.0))
    ds = 0.2
    s = np.arange(-l_in, l_out + 1e-9, ds)
    m = max(5, round(0.8 * length))
    lam = np.linspace(0.1 * length, 0.9 * length, m)
    base = p0[None, :] + lam[:, None] * t[None, :]  # m x 2 points on the edge
    pts = base[:, None, :] + s[None, :, None] * n[None, None, :]  # m x k x 2
    map_xy = pts.astype(np.float32)
    prof = cv2.remap(
        grey, map_xy[..., 0], map_xy[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
    ).astype(np.float64)
    # Levels at the window ends, where the edge and its neighbours (bits inside, the end
    # of the quiet zone outside) blur in least; the median over the edge beats the noise.
    black = float(np.median(prof[:, 0]))
    white = float(np.median(prof[:, -1]))
    contrast = white - black
    if contrast < 20.0:
        return None
    f = np.clip((prof - black) / contrast, 0.0, 1.0)
    area = np.trapezoid(f, s, axis=1)
    s_edge = s[-1] - area
    edge_pts = base + s_edge[:, None] * n[None, :]
    vx, vy, x0, y0 = cv2.fitLine(edge_pts.astype(np.float32), cv2.DIST_L2, 0, 0.01, 0.01).ravel()
    return np.array([x0, y0], dtype=np.float64), np.array([vx, vy], dtype=np.float64)


def _intersect(
    a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]
) -> np.ndarray | None:
    """Intersection of two lines given as (point, direction), or None if parallel."""
    (pa, da), (pb, db) = a, b
    A = np.column_stack([da, -db])
    if abs(np.linalg.det(A)) < 1e-9:
        return None
    u = np.linalg.solve(A, pb - pa)
    return pa + u[0] * da
