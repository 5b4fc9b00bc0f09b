"""GICP registration with small_gicp, plus the quality numbers a localizer reports.

small_gicp (``small-gicp`` on PyPI) was chosen by measurement over open3d ICP and KISS-ICP
(docs/benchmarks.md): its voxelised GICP is the most accurate on our smooth salt terrain and
the fastest per scan. Point clouds here are (N, 3) float64 in metres; transforms are 4x4
``target_from_source``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import small_gicp

from server.autonomy.errors import InvalidInput

INLIER_DISTANCE_M = 0.10
"""A source point within this distance of the target surface counts as an inlier."""

NEAREST_LIMIT_M = 0.5
"""Beyond this distance to the nearest target point a source point has no surface."""


@dataclass(frozen=True)
class Registration:
    """A registration result and its quality.

    Attributes:
        target_from_source: (4, 4) estimated transform.
        converged: The optimiser converged.
        fitness: Fraction of source points within INLIER_DISTANCE_M of the target surface.
        inlier_rmse_m: RMS distance of the inliers (m).
        min_eigen_ratio: Smallest / largest eigenvalue of the translational 3x3 block of the
            GICP Hessian (after removing rotation coupling); near 0 = degenerate.
        n_source: Number of source points used.
    """

    target_from_source: np.ndarray
    converged: bool
    fitness: float
    inlier_rmse_m: float
    min_eigen_ratio: float
    n_source: int

    @property
    def degenerate(self) -> bool:
        return self.min_eigen_ratio < DEGENERATE_EIGEN_RATIO


DEGENERATE_EIGEN_RATIO = 0.005
"""Below this translational eigenvalue ratio a registration is called degenerate."""


def check_points(points: np.ndarray, name: str) -> np.ndarray:
    """(N, 3) finite float64 points, or InvalidInput saying what is wrong."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise InvalidInput(f"{name} must be (N, 3) points in metres, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InvalidInput(f"{name} has NaN or inf coordinates; drop them before registering")
    return p


class Target:
    """A registration target: downsampled cloud with covariances and a KdTree.

    Args:
        points: (N, 3) target points (m).
        downsample_m: Voxel size for downsampling.
    """

    def __init__(self, points: np.ndarray, downsample_m: float) -> None:
        p = check_points(points, "target points")
        if len(p) < 20:
            raise InvalidInput(f"a registration target needs >= 20 points, got {len(p)}")
        self.cloud, self.tree = small_gicp.preprocess_points(
            p, downsampling_resolution=downsample_m, num_neighbors=10, num_threads=1)
        self.points = np.asarray(self.cloud.points())[:, :3]
        # Surface normal of each target point: smallest-eigenvalue axis of its covariance.
        covs = np.asarray(self.cloud.covs())[:, :3, :3]
        _, vecs = np.linalg.eigh(covs)
        self.normals = vecs[:, :, 0]

    def surface_distance(self, points: np.ndarray) -> np.ndarray:
        """Distance (m) from each (N, 3) point to the target surface.

        Point-to-plane distance to the nearest target point's tangent plane, or infinity
        where the nearest point is farther than NEAREST_LIMIT_M (no surface there).
        """
        idx, sq = self.tree.batch_nearest_neighbor_search(np.ascontiguousarray(points), 1)
        idx = np.asarray(idx, dtype=np.int64).reshape(-1)
        near = np.sqrt(np.asarray(sq, dtype=np.float64)).reshape(-1)
        ok = (idx >= 0) & (near < NEAREST_LIMIT_M)
        d = np.full(len(near), np.inf)
        i = idx[ok]
        d[ok] = np.abs(np.einsum("ij,ij->i", points[ok] - self.points[i], self.normals[i]))
        return d


def preprocess(points: np.ndarray, downsample_m: float) -> small_gicp.PointCloud:
    """Downsample and estimate covariances of a source cloud."""
    cloud, _ = small_gicp.preprocess_points(
        check_points(points, "source points"), downsampling_resolution=downsample_m,
        num_neighbors=10, num_threads=1)
    return cloud


def eigen_ratio(hessian: np.ndarray) -> float:
    """Translational conditioning of a 6x6 GICP Hessian ordered (rotation, translation).

    Uses the Schur complement of the rotation block, so translation that only looks
    constrained through coupling with rotation does not count.
    """
    h = np.asarray(hessian, dtype=np.float64)
    if h.shape != (6, 6) or not np.all(np.isfinite(h)):
        return 0.0
    hrr, hrt, htt = h[:3, :3], h[:3, 3:], h[3:, 3:]
    try:
        schur = htt - hrt.T @ np.linalg.solve(hrr + 1e-9 * np.eye(3), hrt)
    except np.linalg.LinAlgError:
        return 0.0
    ev = np.linalg.eigvalsh(0.5 * (schur + schur.T))
    return float(max(ev[0], 0.0) / max(ev[-1], 1e-12))


def register(target: Target, source: small_gicp.PointCloud, init_target_from_source: np.ndarray,
             max_correspondence_m: float, max_iterations: int = 20) -> Registration:
    """GICP of a preprocessed source onto a Target from an initial guess."""
    res = small_gicp.align(target.cloud, source, target.tree,
                           np.asarray(init_target_from_source, dtype=np.float64),
                           registration_type="GICP",
                           max_correspondence_distance=max_correspondence_m, num_threads=1,
                           max_iterations=max_iterations)
    t = np.asarray(res.T_target_source, dtype=np.float64).copy()
    return score(target, source, t, bool(res.converged), np.asarray(res.H))


def score(target: Target, source: small_gicp.PointCloud, target_from_source: np.ndarray,
          converged: bool = True, hessian: np.ndarray | None = None) -> Registration:
    """Fitness and inlier RMSE of ``source`` placed by ``target_from_source`` on the target."""
    src = np.asarray(source.points())[:, :3]
    moved = src @ target_from_source[:3, :3].T + target_from_source[:3, 3]
    d = target.surface_distance(moved)
    inl = d < INLIER_DISTANCE_M
    fitness = float(inl.mean()) if len(d) else 0.0
    rmse = float(np.sqrt(np.mean(d[inl] ** 2))) if inl.any() else float("inf")
    ratio = eigen_ratio(hessian) if hessian is not None else 1.0
    return Registration(target_from_source, converged, fitness, rmse, ratio, len(src))
