"""2-D scan matching (ICP) of planar laser scans.

:func:`scan_points` turns a :class:`~taskprio.interface.LaserScan` into points in the base
frame; :func:`match_scans` finds the rigid motion that aligns a *source* point set with a
*target* one and reports how well they agree (:class:`ScanMatch`), so callers can reject a
bad match instead of trusting it.

Two methods:

* ``"gicp"`` (default): generalised ICP from ``small-gicp``. A planar scan has no extent in
  z, so each point is duplicated at ``z = +-0.1 m``; the covariances then become "flat
  along the wall" in the plane and the 3-D solver behaves as a 2-D plane-to-plane ICP. The
  resulting 3-D transform is projected back to ``(x, y, yaw)``.
* ``"point_to_line"``: numpy + :class:`scipy.spatial.cKDTree` point-to-line ICP with
  Gauss-Newton steps and Huber weights, line normals from the target's neighbours.

Both were measured on synthetic rooms (``benchmarks/navigation.py``, 360 rays, 1 cm noise,
motions up to 0.2 m / 0.3 rad from a guess 30 % off): both reach 1-2 mm median and below
6 mm / 0.1 deg worst case in about 2 ms. GICP is the default because it kept its accuracy
on poses with poor overlap (robot next to a wall or a post) where point-to-line ICP ended
7 cm off; the fitness check flags such matches either way.

Frames and conventions: a pose or motion is ``(x, y, theta)`` in metres and radians, theta
about the frame's z axis (down in this project's NED frames; the maths is the usual
right-handed 2-D one in the x-y coordinates). ``match_scans`` returns
``target_T_source``: a point ``p`` of the source maps to ``R(theta) p + t`` in the target
frame.

Invalid ranges follow ROS REP 117: ``inf`` (no return) and ``NaN`` (erroneous reading) are
dropped, as are ranges outside ``[range_min, range_max]``; a scan with fewer than
``min_points`` valid ranges raises :class:`ScanMatchError` naming what was wrong.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from taskprio.interface import LaserScan
from taskprio.validation import check_vector, short_repr

__all__ = [
    "ScanMatch",
    "ScanMatchError",
    "compose",
    "invert",
    "match_scans",
    "relative",
    "scan_points",
    "surface_normals",
    "transform_points",
]

METHODS = ("gicp", "point_to_line")

#: Half the z spread used to give planar points a 3-D neighbourhood for GICP, m.
_Z_SPREAD = 0.1
#: GICP convergence thresholds (rad, m): small-gicp's defaults (1e-3 m) stop at a few mm.
_GICP_EPS_ROT = 1e-4
_GICP_EPS_TRANS = 1e-4


class ScanMatchError(ValueError):
    """A scan or point set cannot be matched (too few valid points, bad values)."""


@dataclass(frozen=True)
class ScanMatch:
    """Result of :func:`match_scans`.

    Attributes:
        transform: ``target_T_source`` as ``(x, y, theta)`` (m, m, rad).
        fitness: fraction of source points whose nearest target point lies within
            ``inlier_distance`` after alignment (1 = every point explained).
        rmse: root-mean-square distance of those inliers, m.
        converged: whether the solver met its convergence test.
        iterations: solver iterations used.
        num_source, num_target: points used after filtering.
        inlier_distance: the distance that defined inliers, m.
        information: ``3 x 3`` point-to-line information ``J^T J`` of the inliers at the
            solution, per unit residual variance (units 1/m^2, 1/m, 1): the curvature of
            the matching cost in ``(x, y, theta)`` of ``transform`` (translation in the
            target frame, theta about the translated origin). A corridor gives almost no
            information along its axis; see :meth:`covariance` and :meth:`degeneracy`.
    """

    transform: np.ndarray
    fitness: float
    rmse: float
    converged: bool
    iterations: int
    num_source: int
    num_target: int
    inlier_distance: float
    information: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))

    def degeneracy(self) -> float:
        """How poorly the translation is constrained in its weakest direction: the ratio of
        the smallest to the largest eigenvalue of the translation block of
        :attr:`information` (1: walls facing every way, 0: a featureless corridor or a
        single wall)."""
        ev = np.linalg.eigvalsh(self.information[:2, :2])
        return float(ev[0] / ev[1]) if ev[1] > 0 else 0.0

    def covariance(self, sigmas: tuple[float, float, float] | np.ndarray,
                   max_sigma: float = 1.0) -> np.ndarray:
        """Covariance (``3 x 3``, in the frame of :attr:`transform`'s parent) shaped by how
        well the match is constrained: the inverse of :attr:`information` scaled so that the
        best-constrained translation direction has the standard deviation ``sigmas[0]``
        (neighbouring scan points are not independent, so the raw ``rmse^2 J^T J^-1`` is
        far too confident); the weaker directions are looser by the square root of their
        information ratio. The rotation gets at least ``sigmas[2]`` and every eigenvalue
        lies within ``[min(sigmas)^2, max_sigma^2]`` (a degenerate direction stays
        finite). With no information at all it is ``diag(max_sigma^2)``."""
        s = check_vector("sigmas", sigmas, 3, ("x", "y", "theta"), ScanMatchError)
        if np.any(s <= 0) or not (math.isfinite(max_sigma) and max_sigma > 0):
            raise ScanMatchError(f"sigmas and max_sigma must be positive, got {s.tolist()}, "
                                 f"{max_sigma!r}")
        info = 0.5 * (self.information + self.information.T)
        ev_t = np.linalg.eigvalsh(info[:2, :2])
        if not (ev_t[1] > 0 and np.all(np.isfinite(info))):
            return np.eye(3) * max_sigma**2
        # Regularise: information no larger than the best translation direction's times
        # 1e9 in any direction, so the inverse exists.
        cov = np.linalg.inv(info + np.eye(3) * ev_t[1] * 1e-9)
        cov *= s[0] ** 2 * ev_t[1]
        cov[2, 2] = max(cov[2, 2], s[2] ** 2)
        w, v = np.linalg.eigh(0.5 * (cov + cov.T))
        w = np.clip(w, float(np.min(s)) ** 2, max_sigma**2)
        return (v * w) @ v.T

    def acceptable(self, min_fitness: float = 0.6, max_rmse: float = 0.05) -> bool:
        """Whether the match is good enough to use: converged, enough inliers, small error."""
        return bool(self.converged and self.fitness >= min_fitness and self.rmse <= max_rmse)


# ---------------------------------------------------------------------- pose algebra
def compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a (+) b``: the pose ``b`` given in frame ``a``, expressed in ``a``'s parent frame."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return np.array(
        [a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], _wrap(a[2] + b[2])]
    )


def invert(a: np.ndarray) -> np.ndarray:
    """Inverse of the pose ``a``: ``compose(a, invert(a)) == 0``."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return np.array([-c * a[0] - s * a[1], s * a[0] - c * a[1], _wrap(-a[2])])


def relative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a^-1 (+) b``: the pose ``b`` seen from ``a`` (both in the same frame)."""
    return compose(invert(a), b)


def transform_points(pose: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points (n x 2) given in the frame ``pose`` mapped to its parent frame."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    rot = np.array([[c, -s], [s, c]])
    return points @ rot.T + np.asarray(pose[:2])


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


# ---------------------------------------------------------------------- scans
def scan_points(
    scan: LaserScan,
    sensor_pose: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 0.0),
    max_range: float | None = None,
    min_points: int = 1,
) -> np.ndarray:
    """The valid returns of ``scan`` as points (n x 2, m) in the frame that holds the sensor
    at ``sensor_pose`` (the base frame, with the lidar's mounting offset there).

    Args:
        scan: the scan; ``inf``/``NaN``/out-of-range readings are dropped (REP 117).
        sensor_pose: pose of the lidar in the output frame ``(x, y, theta)``.
        max_range: also drop returns beyond this distance, m (``None``: ``range_max``).
        min_points: raise :class:`ScanMatchError` if fewer valid returns remain.
    """
    ranges = np.asarray(scan.ranges, dtype=float).reshape(-1)
    if not (math.isfinite(scan.angle_min) and math.isfinite(scan.angle_increment)):
        raise ScanMatchError(
            f"scan angles must be finite, got angle_min={scan.angle_min!r}, "
            f"angle_increment={scan.angle_increment!r}"
        )
    upper = scan.range_max if max_range is None else min(scan.range_max, float(max_range))
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(ranges) & (ranges >= scan.range_min) & (ranges <= upper)
    if int(valid.sum()) < min_points:
        n_nan = int(np.isnan(ranges).sum())
        n_inf = int(np.isinf(ranges).sum())
        raise ScanMatchError(
            f"scan has {int(valid.sum())} valid ranges of {ranges.size} (NaN: {n_nan}, "
            f"no return: {n_inf}, outside [{scan.range_min}, {upper}]: "
            f"{ranges.size - int(valid.sum()) - n_nan - n_inf}); at least {min_points} needed"
        )
    angles = scan.angle_min + scan.angle_increment * np.flatnonzero(valid)
    r = ranges[valid]
    local = np.stack([r * np.cos(angles), r * np.sin(angles)], axis=1)
    pose = check_vector("sensor_pose", sensor_pose, 3, ("x", "y", "theta"))
    return transform_points(pose, local)


def _check_points(what: str, points: object, min_points: int) -> np.ndarray:
    try:
        arr = np.asarray(points, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ScanMatchError(f"{what} must be an n x 2 array, got {short_repr(points)}") from exc
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ScanMatchError(f"{what} must be an n x 2 array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ScanMatchError(f"{what} has non-finite coordinates: {short_repr(arr)}")
    if len(arr) < min_points:
        raise ScanMatchError(f"{what} has {len(arr)} points; at least {min_points} needed")
    return arr


# ---------------------------------------------------------------------- matching
def match_scans(
    target: np.ndarray,
    source: np.ndarray,
    initial: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 0.0),
    *,
    method: str = "gicp",
    max_correspondence_distance: float = 0.5,
    inlier_distance: float = 0.05,
    max_iterations: int = 40,
    downsampling_resolution: float = 0.02,
    min_points: int = 20,
    target_normals: np.ndarray | None = None,
    source_normals: np.ndarray | None = None,
) -> ScanMatch:
    """Align ``source`` points (n x 2) with ``target`` points (m x 2).

    Args:
        target, source: point sets in their own frames, m (e.g. from :func:`scan_points`).
        initial: guess of ``target_T_source`` ``(x, y, theta)`` (odometry, or the current
            pose estimate); ICP converges to the nearest local optimum of it.
        method: ``"gicp"`` (small-gicp) or ``"point_to_line"`` (numpy/scipy).
        max_correspondence_distance: pairs farther apart are ignored while solving, m.
        inlier_distance: pairs closer than this count as inliers for ``fitness``/``rmse``, m.
        max_iterations: solver iterations at most.
        downsampling_resolution: voxel size the GICP method thins the clouds to, m.
        min_points: fewest points accepted in each set.
        target_normals, source_normals: unit surface normals of the points (n x 2 each,
            in their sets' frames) turned to face the lidar that measured them, e.g. from
            :func:`surface_normals` of each scan on its own. Given both, the solver uses
            ``target_normals`` for its lines and a source point pairs only with target
            points whose surface faces the same way (normals within 90 degrees): the two
            faces of a thin wall, seen from either side, are a few centimetres apart, and
            pairing one with the other pulls the match by a fraction of the wall's
            thickness (a 5 cm wall moved a re-localised pose by 0.7 cm). The ``"gicp"``
            solver does not use them; the fitness, RMSE and information of its result do.

    Returns:
        A :class:`ScanMatch`; check :meth:`ScanMatch.acceptable` before using it.

    Raises:
        ScanMatchError: on too few points, non-finite values or a bad option.

    Example:
        >>> rng = np.random.default_rng(0)
        >>> t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
        >>> room = np.stack([3 * np.cos(t), 2 * np.sin(t) + 0.5 * np.cos(3 * t)], axis=1)
        >>> moved = transform_points(invert(np.array([0.1, -0.05, 0.03])), room)
        >>> m = match_scans(room, moved)
        >>> bool(np.allclose(m.transform, [0.1, -0.05, 0.03], atol=2e-3)), m.acceptable()
        (True, True)
    """
    if method not in METHODS:
        raise ScanMatchError(f"unknown scan matching method {method!r}; use one of {METHODS}")
    for name, value in (
        ("max_correspondence_distance", max_correspondence_distance),
        ("inlier_distance", inlier_distance),
        ("downsampling_resolution", downsampling_resolution),
    ):
        if not (math.isfinite(value) and value > 0):
            raise ScanMatchError(f"{name} must be finite and > 0, got {value!r}")
    tgt = _check_points("target points", target, min_points)
    src = _check_points("source points", source, min_points)
    init = check_vector("initial transform", initial, 3, ("x", "y", "theta"), ScanMatchError)
    tree = cKDTree(tgt)
    if (target_normals is None) != (source_normals is None):
        raise ScanMatchError("give both target_normals and source_normals, or neither")
    if target_normals is None:
        normals, facing = _line_normals(tree, tgt), None
    else:
        normals = _check_normals("target_normals", target_normals, tgt)
        facing = _check_normals("source_normals", source_normals, src)
    if method == "gicp":
        transform, converged, iterations = _gicp(
            tgt, src, init, max_correspondence_distance, max_iterations, downsampling_resolution
        )
    else:
        transform, converged, iterations = _point_to_line(
            tree, normals, src, init, max_correspondence_distance, max_iterations, facing
        )
    moved = transform_points(transform, src)
    dist, idx = _pairs(tree, normals, moved, transform, facing, inlier_distance)
    inliers = np.isfinite(dist)
    fitness = float(inliers.mean())
    rmse = float(np.sqrt(np.mean(dist[inliers] ** 2))) if inliers.any() else math.inf
    information = np.zeros((3, 3))
    if inliers.sum() >= 3:
        jac = _line_jacobian(moved[inliers], normals[idx[inliers]], transform)
        information = jac.T @ jac
    return ScanMatch(
        transform=transform,
        fitness=fitness,
        rmse=rmse,
        converged=converged,
        iterations=iterations,
        num_source=len(src),
        num_target=len(tgt),
        inlier_distance=float(inlier_distance),
        information=information,
    )


def _lift(points: np.ndarray) -> np.ndarray:
    """Planar points duplicated at z = +-_Z_SPREAD (2n x 3)."""
    n = len(points)
    out = np.empty((2 * n, 3))
    out[:n, :2] = points
    out[n:, :2] = points
    out[:n, 2] = _Z_SPREAD
    out[n:, 2] = -_Z_SPREAD
    return out


def _gicp(
    tgt: np.ndarray,
    src: np.ndarray,
    init: np.ndarray,
    max_corr: float,
    max_iterations: int,
    resolution: float,
) -> tuple[np.ndarray, bool, int]:
    import small_gicp  # deferred: a compiled extension, only needed here

    c, s = math.cos(init[2]), math.sin(init[2])
    t_init = np.eye(4)
    t_init[:2, :2] = [[c, -s], [s, c]]
    t_init[:2, 3] = init[:2]
    result = small_gicp.align(
        _lift(tgt),
        _lift(src),
        t_init,
        registration_type="GICP",
        downsampling_resolution=resolution,
        max_correspondence_distance=max_corr,
        max_iterations=max_iterations,
        rotation_epsilon=_GICP_EPS_ROT,
        translation_epsilon=_GICP_EPS_TRANS,
        num_threads=1,
    )
    t = np.asarray(result.T_target_source)
    yaw = math.atan2(t[1, 0], t[0, 0])
    return np.array([t[0, 3], t[1, 3], yaw]), bool(result.converged), int(result.iterations)


def _line_normals(tree: cKDTree, tgt: np.ndarray, k: int = 6) -> np.ndarray:
    """Unit normal of the line through each target point's ``k`` nearest neighbours."""
    k = min(k, len(tgt))
    _, idx = tree.query(tgt, k=k)
    nbrs = tgt[idx]  # n x k x 2
    centred = nbrs - nbrs.mean(axis=1, keepdims=True)
    sxx = np.einsum("nk,nk->n", centred[:, :, 0], centred[:, :, 0])
    syy = np.einsum("nk,nk->n", centred[:, :, 1], centred[:, :, 1])
    sxy = np.einsum("nk,nk->n", centred[:, :, 0], centred[:, :, 1])
    # The eigenvector of the smallest eigenvalue of [[sxx, sxy], [sxy, syy]] in closed
    # form: the line runs at 0.5 atan2(2 sxy, sxx - syy), its normal at 90 degrees to it.
    angle = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    return np.stack([-np.sin(angle), np.cos(angle)], axis=1)


def surface_normals(points: np.ndarray, viewpoint: tuple[float, float] | np.ndarray,
                    k: int = 6) -> np.ndarray:
    """Unit normals (n x 2) of the line through each point's ``k`` nearest neighbours,
    turned to face ``viewpoint`` (where the lidar stood, in the points' frame): the
    normals :func:`match_scans` takes. Compute them on one scan at a time: in points
    merged from scans taken at one spot the nearest neighbours of a point are its own
    repeats along the ray, and their line runs along the ray, not the surface."""
    pts = _check_points("points", points, 2)
    eye = check_vector("viewpoint", viewpoint, 2, ("x", "y"), ScanMatchError)
    normals = _line_normals(cKDTree(pts), pts, k)
    flip = np.einsum("ij,ij->i", normals, eye - pts) < 0
    normals[flip] *= -1.0
    return normals


def _check_normals(what: str, normals: object, points: np.ndarray) -> np.ndarray:
    arr = _check_points(what, normals, 0)
    if arr.shape != points.shape:
        raise ScanMatchError(f"{what} must be one row per point ({points.shape}), got "
                             f"shape {arr.shape}")
    return arr


#: Neighbours searched for a pair that faces the same way as the source point.
_FACING_NEIGHBOURS = 6


def _pairs(tree: cKDTree, normals: np.ndarray, moved: np.ndarray, x: np.ndarray,
           facing: np.ndarray | None, upper: float) -> tuple[np.ndarray, np.ndarray]:
    """Nearest target point of each source point in ``moved`` (already transformed by
    ``x``) within ``upper``: ``(distances, indices)``, ``inf`` where none. With source
    normals ``facing``, the nearest whose oriented normal is within 90 degrees of the
    source point's (turned by ``x``)."""
    dist, idx = tree.query(moved, distance_upper_bound=upper)
    if facing is None:
        return dist, idx
    c, s = math.cos(x[2]), math.sin(x[2])
    turned = facing @ np.array([[c, -s], [s, c]]).T
    found = np.isfinite(dist)
    near = np.where(found, idx, 0)
    wrong = found & (np.einsum("ij,ij->i", normals[near], turned) <= 0.0)
    if not wrong.any():
        return dist, idx
    # The nearest faces the other way: look for the nearest that faces the same way.
    rows = np.flatnonzero(wrong)
    k = min(_FACING_NEIGHBOURS, tree.n)
    kd, ki = tree.query(moved[rows], k=k, distance_upper_bound=upper)
    kd, ki = kd.reshape(len(rows), k), ki.reshape(len(rows), k)
    ok = np.isfinite(kd) & (np.einsum("nkj,nj->nk", normals[np.where(np.isfinite(kd), ki, 0)],
                                      turned[rows]) > 0.0)
    first = np.argmax(ok, axis=1)
    pick = np.arange(len(rows))
    hit = ok[pick, first]
    dist, idx = dist.copy(), idx.copy()
    dist[rows] = np.where(hit, kd[pick, first], math.inf)
    idx[rows] = np.where(hit, ki[pick, first], tree.n)
    return dist, idx


def _line_jacobian(moved: np.ndarray, normals: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Jacobian (n x 3) of the point-to-line residuals ``n . (p - q)`` of the source points
    ``moved`` (already transformed by ``x``) in ``(x, y, theta)``, theta about ``x[:2]``."""
    arm = moved - np.asarray(x[:2])
    dp_dth = np.stack([-arm[:, 1], arm[:, 0]], axis=1)
    return np.column_stack([normals[:, 0], normals[:, 1], np.einsum("ij,ij->i", normals, dp_dth)])


def _point_to_line(
    tree: cKDTree,
    normals: np.ndarray,
    src: np.ndarray,
    init: np.ndarray,
    max_corr: float,
    max_iterations: int,
    facing: np.ndarray | None = None,
    huber: float = 0.02,
) -> tuple[np.ndarray, bool, int]:
    tgt = tree.data
    x = init.astype(float).copy()
    converged = False
    it = 0
    for it in range(1, max_iterations + 1):  # noqa: B007 - reported after the loop
        moved = transform_points(x, src)
        dist, idx = _pairs(tree, normals, moved, x, facing, max_corr)
        ok = np.isfinite(dist)
        if ok.sum() < 3:
            break
        p, q, n = moved[ok], tgt[idx[ok]], normals[idx[ok]]
        r = np.einsum("ij,ij->i", p - q, n)
        # d p / d theta for a rotation about the current translation: perp(p - t).
        jac = _line_jacobian(p, n, x)
        a = np.abs(r)
        w = np.where(a <= huber, 1.0, huber / np.maximum(a, 1e-12))
        h = jac.T @ (jac * w[:, None]) + 1e-9 * np.eye(3)
        delta = -np.linalg.solve(h, jac.T @ (w * r))
        # moved = R(theta) src + t, so the step adds to t and theta directly.
        x = np.array([x[0] + delta[0], x[1] + delta[1], _wrap(x[2] + delta[2])])
        if np.linalg.norm(delta[:2]) < 1e-5 and abs(delta[2]) < 1e-6:
            converged = True
            break
    return x, converged, it
