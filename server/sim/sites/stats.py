"""Feature statistics of a site, measured from its geometry.

Overhangs are measured with rays: from every grid node under a plate's bounding box a ray is
cast straight up from just above the heightfield; a node is *overhung* when the ray meets
mesh geometry (clearance > 2 cm). Connected overhung areas are counted as overhangs.
"""

from __future__ import annotations

import hashlib

import numpy as np
from scipy import ndimage

from server.sim.raycast import MeshRaycaster
from server.sim.sites.fields import SiteGrid
from server.sim.sites.slabs import Slab, merge_meshes, slab_mesh


def mesh_sha256(vertices: np.ndarray, triangles: np.ndarray) -> str:
    """SHA-256 of the mesh arrays (float64 vertices, int32 triangles)."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(triangles, dtype=np.int32).tobytes())
    return h.hexdigest()


def summary(values: np.ndarray) -> dict[str, float]:
    """min / mean / max of a 1-D array, rounded to mm (zeros if empty)."""
    v = np.asarray(values, dtype=np.float64)
    if v.size == 0:
        return {"min": 0.0, "mean": 0.0, "max": 0.0}
    return {"min": round(float(v.min()), 4), "mean": round(float(v.mean()), 4), "max": round(float(v.max()), 4)}


def height_histogram(heights_m: np.ndarray, bins: int = 20) -> dict[str, list[float] | list[int]]:
    """Histogram of node heights: ``bin_edges_m`` (bins + 1) and ``counts`` (bins)."""
    counts, edges = np.histogram(heights_m.ravel(), bins=bins)
    return {"bin_edges_m": [round(float(e), 4) for e in edges], "counts": [int(c) for c in counts]}


def roughness_m(grid: SiteGrid, heights_m: np.ndarray, scale_m: float = 1.0) -> float:
    """RMS height deviation from the ``scale_m`` box-averaged terrain (sub-metre roughness)."""
    width = 2 * int(round(0.5 * scale_m / grid.resolution_m)) + 1
    smooth = ndimage.uniform_filter(heights_m.astype(np.float32), width, mode="nearest")
    return float(np.sqrt(np.mean((heights_m - smooth) ** 2)))


def measure_overhangs(grid: SiteGrid, heights_m: np.ndarray, slabs: list[Slab]) -> dict[str, object]:
    """Count overhangs by casting up-rays from the ground nodes under the plates.

    Returns:
        ``overhang_count`` (connected overhung areas), ``overhang_area_m2``,
        ``overhang_clearance_m`` (min/mean/max ground-to-underside gap) and the overhung node
        mask ``_mask`` ((nx, ny) bool, not JSON; removed by the caller).
    """
    mask = np.zeros(grid.shape, dtype=bool)
    out: dict[str, object] = {
        "overhang_count": 0, "overhang_area_m2": 0.0, "overhang_clearance_m": summary(np.zeros(0)),
    }
    if not slabs:
        out["_mask"] = mask
        return out
    res = grid.resolution_m
    verts, tris = merge_meshes([slab_mesh(s) for s in slabs])
    caster = MeshRaycaster(verts, tris)
    boxes = np.zeros(grid.shape, dtype=bool)  # nodes under any plate's bounding box
    for s in slabs:
        lo = np.clip(np.floor(s.polygon_xy_m.min(axis=0) / res).astype(int), 0, grid.n - 1)
        hi = np.clip(np.ceil(s.polygon_xy_m.max(axis=0) / res).astype(int), 0, grid.n - 1)
        boxes[lo[0] : hi[0] + 1, lo[1] : hi[1] + 1] = True
    ii, jj = np.nonzero(boxes)
    origins = np.column_stack([ii * res, jj * res, heights_m[ii, jj] + 1e-3])
    up = np.tile([0.0, 0.0, 1.0], (len(ii), 1))
    gap, _ = caster.cast(origins, up, max_range_m=5.0)
    hit = np.isfinite(gap) & (gap > 0.02)
    mask[ii[hit], jj[hit]] = True
    _, count = ndimage.label(mask, structure=np.ones((3, 3)))
    out["overhang_count"] = int(count)
    out["overhang_area_m2"] = round(float(hit.sum()) * res * res, 4)
    out["overhang_clearance_m"] = summary(gap[hit] + 1e-3)
    out["_mask"] = mask
    return out
