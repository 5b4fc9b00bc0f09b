"""TerrainMap: a voxel grid of free / occupied / unobserved space and its signed distance field.

Frames and units: every point is in the world frame G (z up), in metres. Voxel ``(i, j, k)``
has its centre at ``origin + resolution_m * (i, j, k)``; the map covers
``[origin - res/2, origin + (shape - 1/2) res]``. The signed distance is positive in free
space, negative inside the terrain and clipped to ``+-truncation_m``.

Queries are batched on (N, 3) arrays and use trilinear interpolation of the voxel-centre
samples (hand-written gather in float32, chunked, two threads for big batches: ~7-12 M
queries/s here, against ~4 M/s for ``scipy.ndimage.map_coordinates(order=1)``).
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from server.autonomy.errors import InvalidInput, MapBuildError
from server.autonomy.mapping.dem_map import heightfield_fields
from server.autonomy.mapping.map_files import load_map_fields, save_map
from server.autonomy.mapping.surface_normals import NormalEstimator
from server.autonomy.mapping.voxels import FREE, OCCUPIED, UNOBSERVED

__all__ = ["FREE", "OCCUPIED", "UNOBSERVED", "Elevation", "TerrainMap"]

_CHUNK = 65536
_THREADED_MIN = 262144


@dataclass(frozen=True)
class Elevation:
    """Top-surface height grid: ``heights[i, j]`` at ``(x0 + i res, y0 + j res)``, NaN if unobserved."""

    x0: float
    y0: float
    resolution_m: float
    heights: np.ndarray


def _as_points(points: np.ndarray) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim == 1 and p.shape[0] == 3:
        p = p[None, :]
    if p.ndim != 2 or p.shape[1] != 3:
        raise InvalidInput(f"points must have shape (N, 3), got {np.shape(points)}")
    if not np.all(np.isfinite(p)):
        raise InvalidInput("points contain NaN or inf")
    return p


@dataclass
class TerrainMap:
    """Voxel map with a truncated signed distance field (see module docstring for frames).

    Attributes:
        resolution_m: Voxel edge (m).
        origin: (3,) centre of voxel (0, 0, 0) in G (m).
        sdf: (nx, ny, nz) float32 signed distance (m), + free, - inside.
        state: (nx, ny, nz) uint8 voxel states UNOBSERVED / FREE / OCCUPIED.
        truncation_m: Distance clip (m), >= 1.0 for maps the planner uses.
        surface_points: (N, 3) float64 surface samples in G (m).
        surface_normals: (N, 3) unit normals pointing into free space.
        metadata: JSON-able dict (site_id, seed, timings, counts, ...).
    """

    resolution_m: float
    origin: np.ndarray
    sdf: np.ndarray
    state: np.ndarray
    truncation_m: float
    surface_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    surface_normals: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.origin = np.asarray(self.origin, dtype=np.float64).reshape(3)
        self.sdf = np.ascontiguousarray(self.sdf, dtype=np.float32)
        self.state = np.ascontiguousarray(self.state, dtype=np.uint8)
        if self.sdf.ndim != 3 or min(self.sdf.shape) < 2:
            raise InvalidInput(f"sdf must be 3-D with every side >= 2, got {self.sdf.shape}")
        if self.state.shape != self.sdf.shape:
            raise InvalidInput(f"state {self.state.shape} and sdf {self.sdf.shape} differ")
        if not self.resolution_m > 0 or not self.truncation_m > 0:
            raise InvalidInput("resolution_m and truncation_m must be positive")
        self.surface_points = np.asarray(self.surface_points, dtype=np.float64).reshape(-1, 3)
        self.surface_normals = np.asarray(self.surface_normals, dtype=np.float64).reshape(-1, 3)
        if len(self.surface_points) != len(self.surface_normals):
            raise InvalidInput("surface_points and surface_normals must have the same length")
        self._normals: Any = None

    # ----------------------------------------------------------------- geometry
    @property
    def shape(self) -> tuple[int, int, int]:
        nx, ny, nz = self.sdf.shape
        return int(nx), int(ny), int(nz)

    @property
    def bounds_min(self) -> np.ndarray:
        return self.origin - 0.5 * self.resolution_m

    @property
    def bounds_max(self) -> np.ndarray:
        return self.origin + (np.asarray(self.shape, dtype=np.float64) - 0.5) * self.resolution_m

    def contains(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: the point lies inside the map's box."""
        p = _as_points(points)
        return np.all((p >= self.bounds_min) & (p <= self.bounds_max), axis=1)

    # ----------------------------------------------------------------- queries
    def _run_chunked(self, p: np.ndarray, width: int, fn: Any) -> np.ndarray:
        n = len(p)
        out = np.empty((n, width) if width > 1 else n, dtype=np.float64)

        def work(s: int) -> None:
            out[s : s + _CHUNK] = fn(p[s : s + _CHUNK])

        starts = range(0, n, _CHUNK)
        if n >= _THREADED_MIN:
            with ThreadPoolExecutor(max_workers=2) as ex:
                list(ex.map(work, starts))
        else:
            for s in starts:
                work(s)
        return out

    def _corners(self, p: np.ndarray) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
        """Eight corner samples, fractions (N,3) float32 and the inside mask of a chunk."""
        nx, ny, nz = self.shape
        u = ((p - self.origin) / self.resolution_m).astype(np.float32)
        lim = np.array([nx - 1, ny - 1, nz - 1], dtype=np.float32) + np.float32(0.5)
        inside = np.all((u >= -0.5) & (u <= lim), axis=1)
        i0f = np.floor(u)
        np.clip(i0f, 0, lim - np.float32(1.5), out=i0f)
        f = u - i0f
        np.clip(f, 0, 1, out=f)
        i0 = i0f.astype(np.int64)
        sy, sx = nz, ny * nz
        base = i0[:, 0] * sx + i0[:, 1] * sy + i0[:, 2]
        flat = self.sdf.reshape(-1)
        offs = (0, 1, sy, sy + 1, sx, sx + 1, sx + sy, sx + sy + 1)
        return [flat.take(base + o, mode="clip") for o in offs], f, inside

    def _distance_chunk(self, p: np.ndarray) -> np.ndarray:
        (c000, c001, c010, c011, c100, c101, c110, c111), f, inside = self._corners(p)
        fx, fy, fz = f[:, 0], f[:, 1], f[:, 2]
        c00 = c000 + (c001 - c000) * fz
        c01 = c010 + (c011 - c010) * fz
        c10 = c100 + (c101 - c100) * fz
        c11 = c110 + (c111 - c110) * fz
        c0 = c00 + (c01 - c00) * fy
        c1 = c10 + (c11 - c10) * fy
        d = (c0 + (c1 - c0) * fx).astype(np.float64)
        d[~inside] = self.truncation_m
        return d

    def _gradient_chunk(self, p: np.ndarray) -> np.ndarray:
        (c000, c001, c010, c011, c100, c101, c110, c111), f, inside = self._corners(p)
        fx, fy, fz = f[:, 0], f[:, 1], f[:, 2]
        gx_, gy_, gz_ = 1 - fx, 1 - fy, 1 - fz
        # Partial derivatives of the trilinear interpolant, in per-voxel units.
        dx = ((c100 - c000) * gy_ * gz_ + (c110 - c010) * fy * gz_
              + (c101 - c001) * gy_ * fz + (c111 - c011) * fy * fz)
        dy = ((c010 - c000) * gx_ * gz_ + (c110 - c100) * fx * gz_
              + (c011 - c001) * gx_ * fz + (c111 - c101) * fx * fz)
        dz = ((c001 - c000) * gx_ * gy_ + (c101 - c100) * fx * gy_
              + (c011 - c010) * gx_ * fy + (c111 - c110) * fx * fy)
        g = np.stack([dx, dy, dz], axis=1).astype(np.float64) / self.resolution_m
        g[~inside] = 0.0
        return g

    def distance(self, points: np.ndarray) -> np.ndarray:
        """(N,) float64 trilinear signed distance (m); ``+truncation_m`` outside the map."""
        p = _as_points(points)
        return self._run_chunked(p, 1, self._distance_chunk)

    def gradient(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) float64 gradient of the trilinear SDF (not normalised); zero outside."""
        p = _as_points(points)
        return self._run_chunked(p, 3, self._gradient_chunk)

    def observed(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: inside the map and the nearest voxel is not UNOBSERVED."""
        p = _as_points(points)
        idx = np.rint((p - self.origin) / self.resolution_m)
        ok = np.all((idx >= 0) & (idx <= np.asarray(self.shape) - 1), axis=1)
        out = np.zeros(len(p), dtype=bool)
        ii = idx[ok].astype(np.int64)
        out[ok] = self.state[ii[:, 0], ii[:, 1], ii[:, 2]] != UNOBSERVED
        return out

    def surface_normals_at_scale(self, points: np.ndarray, scale_m: float) -> np.ndarray:
        """(N, 3) unit PCA normals of the surface points within ``scale_m`` of each point.

        Oriented into free space (along the SDF gradient, or +z where it vanishes). Where fewer
        than 3 surface points lie within the scale, the normalised SDF gradient is returned.
        For scales above 5 voxels the surface points are thinned to one per ``scale / 5`` cell
        first (at most 128 neighbours enter each PCA).
        """
        p = _as_points(points)
        if not scale_m > 0:
            raise InvalidInput(f"scale_m must be positive, got {scale_m}")
        if self._normals is None:
            self._normals = NormalEstimator(self.surface_points, self.resolution_m)
        g = self.gradient(p)
        g[np.linalg.norm(g, axis=1) < 1e-9] = (0.0, 0.0, 1.0)
        g /= np.linalg.norm(g, axis=1, keepdims=True)
        return self._normals.normals(p, scale_m, g)

    # ----------------------------------------------------------------- elevation
    def elevation(self, resolution_m: float | None = None) -> Elevation:
        """Top-surface heights: the highest zero crossing of the SDF in each column.

        Columns without any OCCUPIED voxel are NaN. With ``resolution_m`` the grid is
        resampled (nearest column) at that spacing over the same x-y extent.
        """
        nx, ny, nz = self.shape
        heights = np.full((nx, ny), np.nan)
        for x0 in range(0, nx, 256):
            s = self.sdf[x0 : x0 + 256]
            neg = s <= 0
            has = neg.any(axis=2) & (self.state[x0 : x0 + 256] == OCCUPIED).any(axis=2)
            ktop = nz - 1 - np.argmax(neg[:, :, ::-1], axis=2)
            k1 = np.minimum(ktop + 1, nz - 1)
            s0 = np.take_along_axis(s, ktop[..., None], axis=2)[..., 0].astype(np.float64)
            s1 = np.take_along_axis(s, k1[..., None], axis=2)[..., 0].astype(np.float64)
            frac = np.where(s1 > s0, -s0 / np.maximum(s1 - s0, 1e-12), 0.0)
            h = self.origin[2] + (ktop + np.clip(frac, 0.0, 1.0)) * self.resolution_m
            heights[x0 : x0 + 256] = np.where(has, h, np.nan)
        x0m, y0m = float(self.origin[0]), float(self.origin[1])
        if resolution_m is None or math.isclose(resolution_m, self.resolution_m):
            return Elevation(x0m, y0m, self.resolution_m, heights)
        if not resolution_m > 0:
            raise InvalidInput(f"resolution_m must be positive, got {resolution_m}")
        span = (np.asarray([nx, ny]) - 1) * self.resolution_m
        mx, my = (np.floor(span / resolution_m).astype(int) + 1).tolist()
        ix = np.rint(np.arange(mx) * resolution_m / self.resolution_m).astype(int).clip(0, nx - 1)
        iy = np.rint(np.arange(my) * resolution_m / self.resolution_m).astype(int).clip(0, ny - 1)
        return Elevation(x0m, y0m, float(resolution_m), heights[np.ix_(ix, iy)])

    # ----------------------------------------------------------------- files
    def save(self, directory: str | Path) -> Path:
        """Write ``map.npz``, ``metadata.json`` and ``surface.ply`` into ``directory``."""
        return save_map(self, Path(directory))

    @classmethod
    def load(cls, directory: str | Path) -> TerrainMap:
        """Read a map written by :meth:`save`; raises MapBuildError if it is missing/corrupt."""
        try:
            return cls(**load_map_fields(Path(directory)))
        except InvalidInput as exc:
            raise MapBuildError(f"the map in {directory} is inconsistent ({exc}); "
                                "rebuild the map") from exc

    def counts(self) -> dict[str, int]:
        """Voxel counts per state."""
        free = occ = 0
        for x0 in range(0, self.state.shape[0], 64):  # slabs: no grid-sized temporaries
            slab = self.state[x0 : x0 + 64]
            free += int(np.count_nonzero(slab == FREE))
            occ += int(np.count_nonzero(slab == OCCUPIED))
        return {"unobserved": int(self.state.size) - free - occ, "free": free, "occupied": occ}

    # ----------------------------------------------------------------- DEMs
    @classmethod
    def from_heightfield(
        cls,
        heights: np.ndarray,
        resolution_m: float,
        origin_xy: tuple[float, float] = (0.0, 0.0),
        truncation_m: float = 1.0,
    ) -> TerrainMap:
        """Fully observed map of a DEM ``heights[i, j]`` at ``origin_xy + res (i, j)``.

        The surface is the DEM's triangle mesh (two triangles per cell). Voxel columns sit on
        the DEM nodes. Distances within 4 voxels of the surface are exact distances to that
        mesh (open3d); farther ones come from the voxel EDT, shifted per column by the band
        edge's offset (exact for planes, within half a voxel elsewhere).
        """
        return cls(**heightfield_fields(heights, resolution_m, origin_xy, truncation_m))
