"""Click-to-goal: viser 1.1.1 click events carry only a ray, so intersect it with the terrain."""

from __future__ import annotations

import numpy as np

from server.sim.raycast import MeshRaycaster


class GoalPicker:
    """Intersects click rays with the full-resolution terrain mesh.

    Args:
        vertices: (V, 3) site mesh vertices in G (m).
        triangles: (T, 3) indices.
    """

    def __init__(self, vertices: np.ndarray, triangles: np.ndarray) -> None:
        self._raycaster = MeshRaycaster(vertices, triangles)

    def pick(
        self, ray_origin: tuple[float, float, float], ray_direction: tuple[float, float, float]
    ) -> tuple[float, float, float] | None:
        """The first terrain point hit by the ray in G (m), or None if it misses."""
        o = np.asarray(ray_origin, dtype=float).reshape(1, 3)
        d = np.asarray(ray_direction, dtype=float).reshape(1, 3)
        if not (np.all(np.isfinite(o)) and np.all(np.isfinite(d))) or np.linalg.norm(d) == 0:
            return None
        t, _ = self._raycaster.cast(o, d)
        if not np.isfinite(t[0]):
            return None
        p = o[0] + t[0] * d[0] / np.linalg.norm(d[0])
        return float(p[0]), float(p[1]), float(p[2])
