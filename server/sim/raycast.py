"""Ray casting against a triangle mesh with open3d's ``RaycastingScene`` (~8 M rays/s here).

Shared by the survey scanner, the rover's LiDAR and the console's click-to-goal.
"""

from __future__ import annotations

import numpy as np
import open3d as o3d


class MeshRaycaster:
    """Casts batches of rays against one static triangle mesh.

    Args:
        vertices: (V, 3) vertices in G (m).
        triangles: (T, 3) vertex indices.
    """

    def __init__(self, vertices: np.ndarray, triangles: np.ndarray) -> None:
        if len(vertices) == 0 or len(triangles) == 0:
            raise ValueError("MeshRaycaster needs a non-empty mesh (got no vertices or triangles)")
        self._scene = o3d.t.geometry.RaycastingScene()
        self._scene.add_triangles(
            o3d.core.Tensor.from_numpy(np.ascontiguousarray(vertices, dtype=np.float32)),
            o3d.core.Tensor.from_numpy(np.ascontiguousarray(triangles, dtype=np.uint32)),
        )
        self._warm = False

    def cast(
        self, origins: np.ndarray, directions: np.ndarray, max_range_m: float = np.inf
    ) -> tuple[np.ndarray, np.ndarray]:
        """Cast rays; directions need not be unit length (they are normalised).

        Args:
            origins: (N, 3) ray origins in G (m).
            directions: (N, 3) ray directions in G.
            max_range_m: Hits farther than this count as misses.

        Returns:
            ``(range_m, normal)``: (N,) hit distance along the unit ray (``inf`` for a miss)
            and (N, 3) unit surface normals at the hits (zeros for a miss).
        """
        origins = np.asarray(origins, dtype=np.float32).reshape(-1, 3)
        d = np.asarray(directions, dtype=np.float32).reshape(-1, 3)
        d = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
        rays = o3d.core.Tensor.from_numpy(np.ascontiguousarray(np.hstack([origins, d])))
        ans = self._scene.cast_rays(rays)
        t = ans["t_hit"].numpy().astype(np.float64)
        n = ans["primitive_normals"].numpy().astype(np.float64)
        miss = ~np.isfinite(t) | (t > max_range_m)
        t[miss] = np.inf
        n[miss] = 0.0
        return t, n

    def cast_unit_rays(self, rays: np.ndarray, nthreads: int = 0) -> np.ndarray:
        """Lean cast for big batches: (N, 6) float32 rays (origin, unit direction) in G.

        Args:
            rays: (N, 6) float32 rays.
            nthreads: Threads open3d casts with; 0 = all cores (big survey batches). A
                caller that already runs the cast beside other work (the LiDAR worker)
                passes 1: each ray's result does not depend on it.

        Returns:
            (N,) float32 hit distance (m), ``inf`` for a miss.
        """
        r = o3d.core.Tensor.from_numpy(np.ascontiguousarray(rays, dtype=np.float32))
        return self._scene.cast_rays(r, nthreads=nthreads)["t_hit"].numpy()

    def warm_up(self) -> None:
        """Build the BVH now (open3d builds it lazily at the first query, ~0.6 s for 1.3 M
        triangles), so that the first real cast does not pay for it."""
        if not self._warm:
            self._scene.cast_rays(o3d.core.Tensor.from_numpy(
                np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]], dtype=np.float32)))
            self._warm = True

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Unsigned distance from each (N, 3) point to the mesh (m)."""
        p = o3d.core.Tensor.from_numpy(np.ascontiguousarray(np.asarray(points, dtype=np.float32)))
        return self._scene.compute_distance(p).numpy().astype(np.float64)
