"""A 2-D pose graph on gtsam: Pose2 nodes, odometry / scan-match between-factors and
Huber-robust loop closures, optimised with Levenberg-Marquardt.

Poses are ``(x, y, theta)`` in metres and radians in the map frame; a between-factor
``(i, j, delta)`` says that pose ``j`` seen from pose ``i`` is ``delta`` (``i^-1 (+) j``).
Standard deviations are given per component ``(sigma_x, sigma_y, sigma_theta)`` in m, m,
rad, in the frame of pose ``i``; or a full ``3 x 3`` covariance of ``delta`` (translation in
the frame of pose ``i``, as a scan matcher reports it; e.g. a match in a corridor is loose
along the corridor only), turned into gtsam's tangent space at ``delta`` here.

The graph is small (one node per keyframe, a few hundred at most), so a batch
Levenberg-Marquardt solve after each loop closure costs tens of milliseconds and avoids the
bookkeeping of an incremental solver; between loop closures new nodes take the value of the
previous node composed with their odometry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import gtsam
import numpy as np

from taskprio.validation import check_vector

__all__ = ["PoseGraph", "PoseGraphError"]


class PoseGraphError(ValueError):
    """Bad input to the pose graph (unknown node, non-finite pose, bad sigma)."""


@dataclass(frozen=True)
class _Edge:
    i: int
    j: int
    delta: np.ndarray
    kind: str  # "odometry", "scan", "loop"


class PoseGraph:
    """Pose2 nodes and between-factors; :meth:`optimize` moves the nodes.

    Args:
        prior_sigmas: standard deviations of the prior that anchors the first node.
        huber_k: threshold of the Huber loss on loop closures, in standard deviations
            (a wrong closure then pulls linearly, not quadratically).

    Example:
        >>> g = PoseGraph()
        >>> g.add_node((0.0, 0.0, 0.0))
        0
        >>> g.add_node((1.1, 0.0, 0.0))
        1
        >>> g.add_between(0, 1, (1.0, 0.0, 0.0), (0.01, 0.01, 0.01))
        >>> g.optimize()
        >>> bool(np.allclose(g.pose(1), [1.0, 0.0, 0.0], atol=1e-6))
        True
    """

    def __init__(
        self,
        prior_sigmas: tuple[float, float, float] = (1e-4, 1e-4, 1e-5),
        huber_k: float = 1.345,
    ) -> None:
        if not (math.isfinite(huber_k) and huber_k > 0):
            raise PoseGraphError(f"huber_k must be finite and > 0, got {huber_k!r}")
        self._prior_sigmas = _check_sigmas(prior_sigmas)
        self.huber_k = float(huber_k)
        self._graph = gtsam.NonlinearFactorGraph()
        self._values = gtsam.Values()
        self._edges: list[_Edge] = []
        self._n = 0
        self.last_error: float | None = None

    # ------------------------------------------------------------------ nodes
    def __len__(self) -> int:
        return self._n

    def add_node(self, initial: tuple[float, float, float] | np.ndarray) -> int:
        """Add a node with the initial estimate ``(x, y, theta)``; returns its index. The
        first node is anchored by a tight prior."""
        pose = check_vector("pose graph node", initial, 3, ("x", "y", "theta"), PoseGraphError)
        key = self._n
        self._values.insert(key, gtsam.Pose2(*pose))
        if key == 0:
            noise = gtsam.noiseModel.Diagonal.Sigmas(self._prior_sigmas)
            self._graph.add(gtsam.PriorFactorPose2(0, gtsam.Pose2(*pose), noise))
        self._n += 1
        return key

    def pose(self, i: int) -> np.ndarray:
        """Current estimate of node ``i``, ``(x, y, theta)``."""
        self._check_node(i)
        p = self._values.atPose2(i)
        return np.array([p.x(), p.y(), p.theta()])

    def poses(self) -> np.ndarray:
        """Every node's estimate, ``n x 3``."""
        return np.array([self.pose(i) for i in range(self._n)]).reshape(-1, 3)

    def set_pose(self, i: int, pose: tuple[float, float, float] | np.ndarray) -> None:
        """Overwrite the current estimate of node ``i`` (an initial value for the solver)."""
        self._check_node(i)
        p = check_vector("pose graph node", pose, 3, ("x", "y", "theta"), PoseGraphError)
        self._values.update(i, gtsam.Pose2(*p))

    # ------------------------------------------------------------------ factors
    def add_between(
        self,
        i: int,
        j: int,
        delta: tuple[float, float, float] | np.ndarray,
        sigmas: tuple[float, float, float] | np.ndarray | None,
        kind: str = "odometry",
        covariance: np.ndarray | None = None,
    ) -> None:
        """Constrain pose ``j`` seen from pose ``i`` to be ``delta`` (Gaussian noise of
        ``sigmas``, or of the full ``covariance`` when given; see the module docstring)."""
        self._add(i, j, delta, sigmas, kind, robust=False, covariance=covariance)

    def add_loop_closure(
        self,
        i: int,
        j: int,
        delta: tuple[float, float, float] | np.ndarray,
        sigmas: tuple[float, float, float] | np.ndarray | None,
        covariance: np.ndarray | None = None,
    ) -> None:
        """Like :meth:`add_between` with a Huber loss, for loop closures that may be wrong."""
        self._add(i, j, delta, sigmas, "loop", robust=True, covariance=covariance)

    def edges(self, kind: str | None = None) -> list[tuple[int, int]]:
        """``(i, j)`` of every between-factor (of one ``kind`` if given)."""
        return [(e.i, e.j) for e in self._edges if kind is None or e.kind == kind]

    def _add(
        self, i: int, j: int, delta: object, sigmas: object, kind: str, robust: bool,
        covariance: np.ndarray | None = None,
    ) -> None:
        self._check_node(i)
        self._check_node(j)
        if i == j:
            raise PoseGraphError(f"a between-factor needs two different nodes, got {i} and {j}")
        d = check_vector(f"{kind} edge delta", delta, 3, ("x", "y", "theta"), PoseGraphError)
        if covariance is not None:
            noise = gtsam.noiseModel.Gaussian.Covariance(_tangent_covariance(d, covariance))
        elif sigmas is None:
            raise PoseGraphError(f"a {kind} edge needs sigmas or a covariance")
        else:
            noise = gtsam.noiseModel.Diagonal.Sigmas(_check_sigmas(sigmas))
        if robust:
            noise = gtsam.noiseModel.Robust.Create(
                gtsam.noiseModel.mEstimator.Huber.Create(self.huber_k), noise
            )
        self._graph.add(gtsam.BetweenFactorPose2(i, j, gtsam.Pose2(*d), noise))
        self._edges.append(_Edge(i, j, d, kind))

    def _check_node(self, i: int) -> None:
        if not (isinstance(i, int | np.integer) and 0 <= int(i) < self._n):
            raise PoseGraphError(f"no node {i!r} in the pose graph (it has {self._n} nodes)")

    # ------------------------------------------------------------------ solve
    def optimize(self, max_iterations: int = 100) -> None:
        """Move every node to the least-squares optimum (Levenberg-Marquardt); stores the
        final graph error in :attr:`last_error`."""
        if self._n == 0:
            return
        params = gtsam.LevenbergMarquardtParams()
        params.setMaxIterations(int(max_iterations))
        result = gtsam.LevenbergMarquardtOptimizer(self._graph, self._values, params).optimize()
        self._values = result
        self.last_error = float(self._graph.error(result))

    def error(self) -> float:
        """Total weighted squared error of the graph at the current estimate."""
        return float(self._graph.error(self._values))

    def marginal_covariance(self, i: int) -> np.ndarray:
        """3 x 3 marginal covariance of node ``i`` at the current estimate (x, y, theta in
        the node's own frame, gtsam's convention)."""
        self._check_node(i)
        return np.asarray(gtsam.Marginals(self._graph, self._values).marginalCovariance(i))


def _tangent_covariance(delta: np.ndarray, covariance: object) -> np.ndarray:
    """``covariance`` of ``(x, y, theta)`` with the translation in the parent frame of
    ``delta``, as gtsam's Pose2 tangent-space covariance at ``delta`` (translation in
    ``delta``'s own frame): ``A C A^T`` with ``A = diag(R(theta)^T, 1)``."""
    try:
        cov = np.asarray(covariance, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PoseGraphError(f"covariance must be a 3 x 3 array, got {covariance!r}") from exc
    if cov.shape != (3, 3) or not np.all(np.isfinite(cov)):
        raise PoseGraphError(f"covariance must be a finite 3 x 3 array, got {cov.tolist()}")
    cov = 0.5 * (cov + cov.T)
    if np.linalg.eigvalsh(cov)[0] <= 0:
        raise PoseGraphError(f"covariance must be positive definite, got {cov.tolist()}")
    c, s = math.cos(delta[2]), math.sin(delta[2])
    a = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    return a @ cov @ a.T


def _check_sigmas(sigmas: object) -> np.ndarray:
    s = check_vector("sigmas", sigmas, 3, ("x", "y", "theta"), PoseGraphError)
    if np.any(s <= 0):
        raise PoseGraphError(f"sigmas must be positive, got {s.tolist()}")
    return s
