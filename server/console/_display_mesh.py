"""The terrain as the console shows it: a decimated mesh coloured by elevation.

A 40 m site at 5 cm is ~640k vertices; browsers draw ~100-200k triangles smoothly. Vertex
clustering keeps overhang slabs (unlike a heightfield resample) and is fast.
"""

from __future__ import annotations

import numpy as np
import open3d as o3d
import trimesh

from server.console._colors import elevation_colors


def decimate_mesh(
    vertices: np.ndarray, triangles: np.ndarray, cell_m: float = 0.12
) -> tuple[np.ndarray, np.ndarray]:
    """Decimate a mesh by vertex clustering.

    Args:
        vertices: (V, 3) in G (m).
        triangles: (T, 3) indices.
        cell_m: Cluster cell size (m); larger is coarser.

    Returns:
        (vertices, triangles) of the decimated mesh, degenerate triangles removed.
    """
    if cell_m <= 0:
        raise ValueError(f"cell_m must be positive (got {cell_m})")
    mesh = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(np.asarray(vertices, dtype=np.float64)),
        o3d.utility.Vector3iVector(np.asarray(triangles, dtype=np.int32)),
    )
    small = mesh.simplify_vertex_clustering(
        voxel_size=cell_m, contraction=o3d.geometry.SimplificationContraction.Average
    )
    small.remove_degenerate_triangles()
    small.remove_unreferenced_vertices()
    return np.asarray(small.vertices), np.asarray(small.triangles)


def display_mesh(
    vertices: np.ndarray, triangles: np.ndarray, cell_m: float = 0.12
) -> trimesh.Trimesh:
    """The decimated terrain with per-vertex elevation colours, ready for ``add_mesh_trimesh``."""
    v, t = decimate_mesh(vertices, triangles, cell_m)
    colors = elevation_colors(v[:, 2])
    alpha = np.full((len(v), 1), 255, dtype=np.uint8)
    return trimesh.Trimesh(
        vertices=v, faces=t, vertex_colors=np.hstack([colors, alpha]), process=False
    )
