"""Site meshes to and from PLY files (binary, float64 vertices kept exact; read via trimesh)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import trimesh

from server.autonomy.errors import InvalidInput
from server.sim.site import Site


def save_site_mesh(site: Site, path_ply: str | os.PathLike[str]) -> Path:
    """Write the site's triangle mesh to a binary PLY file.

    Args:
        site: The site (vertices in G, metres).
        path_ply: Output file; its folder must exist and be writable.

    Returns:
        The path written.

    Raises:
        InvalidInput: The folder is missing or not writable, or the path is a folder.
    """
    path = Path(path_ply)
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise InvalidInput(f"{path} is a folder; give a file name such as {path / 'site.ply'}")
    if not parent.is_dir():
        raise InvalidInput(f"cannot write {path}: folder {parent} does not exist; create it first")
    if not os.access(parent, os.W_OK):
        raise InvalidInput(f"cannot write {path}: folder {parent} is not writable; choose another")
    verts = np.ascontiguousarray(site.vertices, dtype="<f8")
    tris = np.asarray(site.triangles)
    faces = np.empty(len(tris), dtype=[("n", "u1"), ("v", "<i4", (3,))])
    faces["n"] = 3
    faces["v"] = tris
    header = (
        "ply\nformat binary_little_endian 1.0\ncomment europa-nav site mesh, frame G, metres\n"
        f"element vertex {len(verts)}\nproperty double x\nproperty double y\nproperty double z\n"
        f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    try:
        with path.open("wb") as fh:
            fh.write(header.encode("ascii"))
            fh.write(verts.tobytes())
            fh.write(faces.tobytes())
    except OSError as exc:
        raise InvalidInput(f"cannot write {path}: {exc}") from exc
    return path


def load_site_mesh(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """Read a triangle mesh (PLY, or any format trimesh reads).

    Returns:
        ``(vertices (V, 3) float64, triangles (T, 3) int32)``.

    Raises:
        InvalidInput: Missing or unreadable file, or a file without triangles.
    """
    p = Path(path)
    if not p.is_file():
        raise InvalidInput(f"mesh file {p} does not exist")
    try:
        mesh = trimesh.load(p, process=False, force="mesh")
    except Exception as exc:  # trimesh raises many types for malformed files
        raise InvalidInput(f"cannot read mesh {p}: {exc}") from exc
    if not isinstance(mesh, trimesh.Trimesh):
        raise InvalidInput(f"mesh file {p} is not a triangle mesh")
    verts = np.asarray(mesh.vertices, dtype=np.float64)
    tris = np.asarray(mesh.faces, dtype=np.int32)
    if len(verts) == 0 or len(tris) == 0:
        raise InvalidInput(f"mesh file {p} holds no triangles")
    return verts, tris
