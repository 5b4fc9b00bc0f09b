"""Undercut plates: thin closed slabs standing out over the ground (true 3-D overhangs).

A slab is a convex polygon in x, y extruded between two horizontal planes. Its inner part is
embedded in a ridge; its outer edge stands out over the ground with a clearance a wheel
(radius 0.125 m) can drive under, so the wheel jams against the plate's edge (paper V).
Each slab mesh is closed (watertight) with outward normals; the ground under it is the
heightfield, which stays complete.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from server.autonomy.errors import InvalidInput


@dataclass(frozen=True)
class Slab:
    """One extruded plate.

    Attributes:
        polygon_xy_m: (K, 3 <= K) convex polygon in G, counter-clockwise seen from above (m).
        z_bottom_m: Height of the underside in G (m).
        z_top_m: Height of the top in G (m).
    """

    polygon_xy_m: np.ndarray
    z_bottom_m: float
    z_top_m: float

    def to_dict(self) -> dict[str, object]:
        """JSON-able description (polygon as a list of [x, y])."""
        return {
            "polygon_xy_m": np.round(self.polygon_xy_m, 4).tolist(),
            "z_bottom_m": round(self.z_bottom_m, 4),
            "z_top_m": round(self.z_top_m, 4),
        }


def convex_polygon(points_xy: np.ndarray) -> np.ndarray:
    """Convex hull of (N, 2) points, counter-clockwise -> (K, 2)."""
    pts = np.asarray(points_xy, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3:
        raise InvalidInput(f"a slab polygon needs >= 3 (x, y) points, got shape {pts.shape}")
    hull = ConvexHull(pts)
    return pts[hull.vertices]  # scipy returns 2-D hull vertices counter-clockwise


def slab_mesh(slab: Slab) -> tuple[np.ndarray, np.ndarray]:
    """Closed triangle mesh of a slab: top and bottom fans plus side quads, normals outward.

    Returns:
        ``(vertices (2K, 3) float64, triangles (4K - 4, 3) int32)``.
    """
    poly = np.asarray(slab.polygon_xy_m, dtype=np.float64)
    k = len(poly)
    if k < 3:
        raise InvalidInput(f"slab polygon has {k} vertices; it needs at least 3")
    if not slab.z_top_m > slab.z_bottom_m:
        raise InvalidInput(
            f"slab top {slab.z_top_m} m must be above its bottom {slab.z_bottom_m} m"
        )
    verts = np.concatenate(
        [
            np.column_stack([poly, np.full(k, slab.z_top_m)]),
            np.column_stack([poly, np.full(k, slab.z_bottom_m)]),
        ]
    )
    a = np.arange(1, k - 1)
    top = np.column_stack([np.zeros(k - 2, np.int64), a, a + 1])
    bottom = np.column_stack([np.full(k - 2, k), k + a + 1, k + a])
    i = np.arange(k)
    j = (i + 1) % k
    side1 = np.column_stack([k + i, k + j, j])
    side2 = np.column_stack([k + i, j, i])
    tris = np.concatenate([top, bottom, side1, side2]).astype(np.int32)
    return verts, tris


def merge_meshes(parts: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate meshes into one (vertex indices offset) -> (float64 (V, 3), int32 (T, 3))."""
    n_v = sum(len(v) for v, _ in parts)
    n_t = sum(len(t) for _, t in parts)
    if n_v >= np.iinfo(np.int32).max:
        raise InvalidInput(f"merged mesh has {n_v} vertices, too many for int32 indices")
    verts = np.empty((n_v, 3), dtype=np.float64)
    tris = np.empty((n_t, 3), dtype=np.int32)
    ov = ot = 0
    for v, t in parts:
        verts[ov : ov + len(v)] = v
        tris[ot : ot + len(t)] = t
        if ov:
            tris[ot : ot + len(t)] += ov
        ov += len(v)
        ot += len(t)
    return verts, tris


def ledge_polygon(
    rng: np.random.Generator,
    face_xy_m: np.ndarray,
    outward: np.ndarray,
    length_m: float,
    protrusion_m: float,
    embed_m: float,
) -> np.ndarray:
    """An irregular convex plate outline sticking out of a wall.

    Args:
        rng: Random generator (outline jitter).
        face_xy_m: (2,) point on the wall face in G (m).
        outward: (2,) unit vector from the wall into the free side.
        length_m: Plate length along the wall (m).
        protrusion_m: How far the outer edge stands out from the face (m).
        embed_m: How deep the plate reaches into the wall (m).

    Returns:
        (K, 2) convex polygon, counter-clockwise.
    """
    n = np.asarray(outward, dtype=np.float64)
    n = n / np.linalg.norm(n)
    t = np.array([-n[1], n[0]])
    along = np.linspace(-0.5, 0.5, 5) * length_m
    out = protrusion_m * (1.0 + rng.uniform(-0.25, 0.1, 5))
    out[[0, -1]] *= rng.uniform(0.4, 0.8, 2)  # rounded-off corners
    outer = along[:, None] * t + out[:, None] * n
    inner = np.array([-0.5, 0.5])[:, None] * length_m * t - embed_m * n
    pts = np.asarray(face_xy_m, dtype=np.float64) + np.concatenate([outer, inner])
    return convex_polygon(pts)
