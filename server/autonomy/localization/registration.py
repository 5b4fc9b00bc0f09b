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
MIN_RESIDUAL_SIGMA_M = 0.005
"""Floor of the residual sigma used for the point-to-plane information (m)."""
TRUNCATION_M = 0.05
"""Clip of the surface distance in truncated_rms_m (m)."""
HESSIAN_INFLATION = 5.0
"""GICP Hessians are divided by this: neighbouring residuals are not independent."""
DEGENERATE_SIGMA_M = 0.1
"""A registration whose weakest translation sigma exceeds this is degenerate (m)."""


@dataclass(frozen=True)
class Registration:
    """A registration result and its quality.

    Attributes:
        target_from_source: (4, 4) estimated transform.
        converged: The optimiser converged.
        fitness: Fraction of source points within INLIER_DISTANCE_M of the target surface.
        inlier_rmse_m: RMS distance of the inliers (m).
        min_eigen_ratio: Smallest / largest eigenvalue of the translational 3x3 block of the
            GICP Hessian (after removing rotation coupling).
        n_source: Number of source points used.
        sigma_m: Weakest-direction translation sigma (m) from ``information``.
        information: 6x6 point-to-plane information of the inliers (rotation, translation
            order, right perturbation; divided by HESSIAN_INFLATION when used).
        truncated_rms_m: RMS of the surface distances clipped at TRUNCATION_M (points off
            any surface count as TRUNCATION_M): a finer ranking than fitness.
    """

    target_from_source: np.ndarray
    converged: bool
    fitness: float
    inlier_rmse_m: float
    min_eigen_ratio: float
    n_source: int
    sigma_m: float = 0.0
    information: np.ndarray | None = None
    truncated_rms_m: float = float("inf")

    @property
    def degenerate(self) -> bool:
        return self.sigma_m > DEGENERATE_SIGMA_M

    def noise_information(self, floor_xyz_m: float, floor_rot_rad: float) -> np.ndarray:
        """6x6 information (rotation, translation) for a pose-graph factor: the Hessian
        divided by HESSIAN_INFLATION, its covariance floored by the given sigmas."""
        h = self.information if self.information is not None else np.zeros((6, 6))
        cov = np.linalg.inv(h / HESSIAN_INFLATION + 1e-6 * np.eye(6))
        cov = cov + np.diag([floor_rot_rad**2] * 3 + [floor_xyz_m**2] * 3)
        info = np.linalg.inv(0.5 * (cov + cov.T))
        return 0.5 * (info + info.T)


def check_points(points: np.ndarray, name: str) -> np.ndarray:
    """(N, 3) finite float64 points, or InvalidInput saying what is wrong."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise InvalidInput(f"{name} must be (N, 3) points in metres, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InvalidInput(f"{name} has NaN or inf coordinates; drop them before registering")
    return p


class Surface:
    """A surface for scoring registrations: points with unit normals and a KdTree.

    Args:
        points: (N, 3) surface points (m).
        normals: (N, 3) unit normals, or None to estimate them (PCA of 10 neighbours).
    """

    def __init__(self, points: np.ndarray, normals: np.ndarray | None = None) -> None:
        p = check_points(points, "surface points")
        if normals is None or np.shape(normals) != p.shape:
            cloud, _ = small_gicp.preprocess_points(p, downsampling_resolution=1e-4,
                                                    num_neighbors=10, num_threads=1)
            p = np.asarray(cloud.points())[:, :3].copy()
            _, vecs = np.linalg.eigh(np.asarray(cloud.covs())[:, :3, :3])
            normals = vecs[:, :, 0]
        self.points = p
        self.normals = np.asarray(normals, dtype=np.float64)
        self.tree = small_gicp.KdTree(p, num_threads=1)

    def surface_distance(self, points: np.ndarray) -> np.ndarray:
        """Distance (m) from each (N, 3) point to the surface.

        Point-to-plane distance to the nearest surface point's tangent plane, or infinity
        where the nearest point is farther than NEAREST_LIMIT_M (no surface there).
        """
        return match_surface(self.tree, self.points, self.normals, points)[0]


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
        return match_surface(self.tree, self.points, self.normals, points)[0]


def match_surface(tree: small_gicp.KdTree, surf_points: np.ndarray, surf_normals: np.ndarray,
                  points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Point-to-plane distances (N,) and matched unit normals (N, 3) of (N, 3) points.

    Each point is matched to its nearest surface point; farther than NEAREST_LIMIT_M it has
    no surface (distance inf, normal 0).
    """
    idx, sq = tree.batch_nearest_neighbor_search(np.ascontiguousarray(points), 1)
    idx = np.asarray(idx, dtype=np.int64).reshape(-1)
    near = np.sqrt(np.asarray(sq, dtype=np.float64)).reshape(-1)
    ok = (idx >= 0) & (near < NEAREST_LIMIT_M)
    d = np.full(len(near), np.inf)
    n = np.zeros((len(near), 3))
    i = idx[ok]
    n[ok] = surf_normals[i]
    d[ok] = np.abs(np.einsum("ij,ij->i", points[ok] - surf_points[i], n[ok]))
    return d, n


def point_to_plane_information(points_source: np.ndarray, normals_source: np.ndarray,
                               sigma_m: float) -> np.ndarray:
    """6x6 information (rotation, translation; right perturbation) of point-to-plane
    residuals with unit normals in the source frame and residual sigma ``sigma_m``.

    The classic degeneracy analysis: on a plane the in-plane translations and the rotation
    about the normal get no information, whatever the point count.
    """
    j = np.hstack([np.cross(points_source, normals_source), normals_source])
    return (j.T @ j) / (sigma_m * sigma_m)


def preprocess(points: np.ndarray, downsample_m: float) -> small_gicp.PointCloud:
    """Downsample and estimate covariances of a source cloud."""
    cloud, _ = small_gicp.preprocess_points(
        check_points(points, "source points"), downsampling_resolution=downsample_m,
        num_neighbors=10, num_threads=1)
    return cloud


def translation_eigenvalues(hessian: np.ndarray) -> np.ndarray:
    """Eigenvalues (ascending, 1/m^2) of the translational information of a 6x6 GICP
    Hessian ordered (rotation, translation): the Schur complement of the rotation block, so
    translation that only looks constrained through coupling with rotation does not count.
    Zeros if the Hessian is unusable.
    """
    h = np.asarray(hessian, dtype=np.float64)
    if h.shape != (6, 6) or not np.all(np.isfinite(h)):
        return np.zeros(3)
    hrr, hrt, htt = h[:3, :3], h[:3, 3:], h[3:, 3:]
    try:
        schur = htt - hrt.T @ np.linalg.solve(hrr + 1e-9 * np.eye(3), hrt)
    except np.linalg.LinAlgError:
        return np.zeros(3)
    return np.maximum(np.linalg.eigvalsh(0.5 * (schur + schur.T)), 0.0)


def eigen_ratio(hessian: np.ndarray) -> float:
    """Smallest / largest translational eigenvalue (see translation_eigenvalues)."""
    ev = translation_eigenvalues(hessian)
    return float(ev[0] / max(ev[-1], 1e-12))


def translation_sigma_m(hessian: np.ndarray, inflation: float = HESSIAN_INFLATION) -> float:
    """1-sigma translation uncertainty (m) in the weakest direction, from the Hessian
    divided by ``inflation`` (neighbouring residuals are not independent)."""
    ev = translation_eigenvalues(hessian)
    return float(np.sqrt(inflation / ev[0])) if ev[0] > 0 else float("inf")


def register(target: Target, source: small_gicp.PointCloud, init_target_from_source: np.ndarray,
             max_correspondence_m: float, max_iterations: int = 20,
             surface: Surface | None = None) -> Registration:
    """GICP of a preprocessed source onto a Target from an initial guess."""
    res = small_gicp.align(target.cloud, source, target.tree,
                           np.asarray(init_target_from_source, dtype=np.float64),
                           registration_type="GICP",
                           max_correspondence_distance=max_correspondence_m, num_threads=1,
                           max_iterations=max_iterations)
    t = np.asarray(res.T_target_source, dtype=np.float64).copy()
    return score(surface or target, source, t, bool(res.converged), np.asarray(res.H))


def score(target: Target | Surface, source: small_gicp.PointCloud,
          target_from_source: np.ndarray, converged: bool = True,
          hessian: np.ndarray | None = None) -> Registration:
    """Fitness and inlier RMSE of ``source`` placed by ``target_from_source`` on a surface."""
    src = np.asarray(source.points())[:, :3]
    rot = target_from_source[:3, :3]
    moved = src @ rot.T + target_from_source[:3, 3]
    d, normals = match_surface(target.tree, target.points, target.normals, moved)
    inl = d < INLIER_DISTANCE_M
    fitness = float(inl.mean()) if len(d) else 0.0
    rmse = float(np.sqrt(np.mean(d[inl] ** 2))) if inl.any() else float("inf")
    trunc = float(np.sqrt(np.mean(np.minimum(d, TRUNCATION_M) ** 2))) if len(d) else float("inf")
    # Degeneracy and pose-graph weight from point-to-plane information of the inliers (the
    # GICP Hessian credits in-plane directions through its regularised covariances).
    sigma_r = max(rmse if np.isfinite(rmse) else INLIER_DISTANCE_M, MIN_RESIDUAL_SIGMA_M)
    info = point_to_plane_information(src[inl], normals[inl] @ rot, sigma_r)
    ratio = eigen_ratio(info)
    sigma = translation_sigma_m(info)
    return Registration(target_from_source, converged, fitness, rmse, ratio, len(src), sigma,
                        info, trunc)
