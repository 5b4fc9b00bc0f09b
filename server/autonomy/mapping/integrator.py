"""Ray integration: scanner origins + returns -> free / occupied / unobserved voxels -> TerrainMap.

Frames and units: G (z up), metres. Each ray runs from its scanner origin to its return.
The return's voxel becomes OCCUPIED; the last ``carve_m`` of the beam before it becomes FREE
(sampled every ``carve_step_voxels`` voxels, vectorised over rays; occupied wins over free).
Rays from one station that end in the same voxel carve (almost) the same voxels, so only one
of them is carved. Everything else stays UNOBSERVED.

Inside / outside for the signed distance (see :func:`inside_mask`): in each column, a voxel
that is not FREE is solid below the lowest return, or where the nearest observed voxel above
it is OCCUPIED. Columns with no return take the top of the nearest column that has one, so
scan shadows and holes are closed rather than turned into pits. Unobserved voxels keep their
UNOBSERVED state either way.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from server.autonomy.errors import InvalidInput, MapBuildError
from server.autonomy.mapping.esdf import signed_distance
from server.autonomy.mapping.grid import GridSpec
from server.autonomy.mapping.stage_timer import StageTimer
from server.autonomy.terrain_map import FREE, OCCUPIED, TerrainMap

_SLAB = 64
_THREADED_MIN_RAYS = 65536


@dataclass(frozen=True)
class IntegratorParams:
    """Ray integration settings.

    Attributes:
        resolution_m: Voxel edge (m).
        truncation_m: SDF truncation (m); exact Euclidean distances up to it.
        carve_m: Length of beam carved free before each return (m).
        carve_step_voxels: Sampling step along the beam, in voxels.
        inside_depth_m: How far below the lowest return the grid reaches (m).
        threads: Worker threads for carving and the EDT.
    """

    resolution_m: float = 0.05
    truncation_m: float = 1.0
    carve_m: float = 2.0
    carve_step_voxels: float = 1.0
    inside_depth_m: float = 1.0
    threads: int = 2

    def validate(self) -> None:
        if not self.resolution_m > 0:
            raise InvalidInput(f"resolution_m must be positive, got {self.resolution_m}")
        if not self.truncation_m >= self.resolution_m:
            raise InvalidInput("truncation_m must be at least one voxel")
        if not (self.carve_m >= 0 and self.carve_step_voxels > 0 and self.inside_depth_m > 0):
            raise InvalidInput("carve_m >= 0, carve_step_voxels > 0, inside_depth_m > 0 needed")


def grid_for_points(
    points: np.ndarray,
    params: IntegratorParams,
    bounds_xy: tuple[float, float, float, float] | None = None,
) -> GridSpec:
    """Grid covering ``bounds_xy`` = (xmin, ymin, xmax, ymax) (default: the points) in x-y
    and the returns' heights padded by the truncation above and ``inside_depth_m`` below."""
    lo = points.min(axis=0).astype(np.float64)
    hi = points.max(axis=0).astype(np.float64)
    if bounds_xy is not None:
        lo[:2] = bounds_xy[:2]
        hi[:2] = bounds_xy[2:]
    lo[2] -= params.inside_depth_m + params.resolution_m
    hi[2] += params.truncation_m + params.resolution_m
    return GridSpec.covering(lo, hi, params.resolution_m)


def _linear_index(grid: GridSpec, vox: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear indices of (N, 3) voxel indices and the in-grid mask."""
    nx, ny, nz = grid.shape
    ok = np.all((vox >= 0) & (vox < np.asarray(grid.shape)), axis=1)
    lin = (vox[:, 0] * ny + vox[:, 1]) * nz + vox[:, 2]
    return lin, ok


def carve_free(
    flat_state: np.ndarray,
    grid: GridSpec,
    origins: np.ndarray,
    hits: np.ndarray,
    params: IntegratorParams,
) -> None:
    """Mark the last ``carve_m`` of each beam FREE in ``flat_state`` (raveled, in place).

    Samples every ``carve_step_voxels`` from the return back towards the origin, in float32
    voxel units (compiled: ``map_kernels.carve_rays``), over ``params.threads`` threads.

    Args:
        flat_state: Raveled (nx ny nz,) uint8 state grid.
        grid: Its placement.
        origins: (R, 3) scanner origins in G (m), or (3,) / (1, 3) for one scanner position.
        hits: (R, 3) returns in G (m).
        params: Carving length and step.
    """
    # the compiled loop (numba): loaded when rays are first integrated
    from server.autonomy.mapping.map_kernels import carve_rays

    res = grid.resolution_m
    step = params.carve_step_voxels
    n_samples = int(np.ceil(params.carve_m / (res * step)))
    if n_samples == 0 or len(hits) == 0:
        return
    hits = np.ascontiguousarray(hits, dtype=np.float64).reshape(-1, 3)
    origins = np.ascontiguousarray(origins, dtype=np.float64).reshape(-1, 3)
    org = np.asarray(grid.origin, dtype=np.float64)
    shape = np.asarray(grid.shape, dtype=np.int64)
    # Voxel units with +0.5, so that truncation of a non-negative value is the nearest centre.
    steps = np.float32(0.5) + np.float32(step) * np.arange(n_samples, dtype=np.float32)
    bounds = np.linspace(0, len(hits), max(1, params.threads) + 1).astype(np.int64)
    parts = [(int(lo), int(hi)) for lo, hi in zip(bounds[:-1], bounds[1:], strict=True) if hi > lo]

    def carve(part: tuple[int, int]) -> None:
        carve_rays(flat_state, hits, origins, org, res, steps, shape, part[0], part[1])

    if len(parts) > 1 and len(hits) >= _THREADED_MIN_RAYS:
        # The kernel releases the GIL; every writer stores the same value (FREE).
        with ThreadPoolExecutor(max_workers=len(parts)) as ex:
            list(ex.map(carve, parts))
    else:
        carve((0, len(hits)))


def _column_extent(
    state: np.ndarray, fill_window: int, threads: int = 2
) -> tuple[np.ndarray, np.ndarray]:
    """(kbot, ktop) of OCCUPIED voxels per column. A column without any takes the nearest
    such column's top, capped below its own lowest FREE voxel (so a scan shadow takes the
    ground of its surroundings but never rises into space that was seen to be empty)."""
    # the compiled column scan (numba): loaded when a map is first finished
    from server.autonomy.mapping.map_kernels import column_stats

    nx, ny, nz = state.shape
    ktop = np.empty((nx, ny), dtype=np.int32)
    kbot = np.empty((nx, ny), dtype=np.int32)
    kfree = np.empty((nx, ny), dtype=np.int32)  # lowest FREE voxel (nz if none)
    has = np.empty((nx, ny), dtype=bool)
    _over_slabs(nx, threads, lambda x0, x1: column_stats(state, x0, x1, has, ktop, kbot, kfree))
    if not has.any():
        raise MapBuildError("no returns fell inside the map; check the cloud and the bounds")
    if not has.all():
        idx = ndimage.distance_transform_edt(~has, return_distances=False, return_indices=True)
        # A shadow is cast by something higher than the ground behind it, so take the lowest
        # observed top within ``fill_window`` columns where there is one (else the nearest),
        # and keep the ground below any free space observed in the column itself.
        filled = ktop[idx[0], idx[1]]
        low = ndimage.minimum_filter(np.where(has, ktop, np.int32(nz)), size=fill_window)
        filled = np.minimum(np.minimum(filled, low), kfree - 1)
        ktop = np.where(has, ktop, filled)
        kbot = np.where(has, kbot, filled + 1)
    return kbot, ktop


def _over_slabs(nx: int, threads: int, fn: Callable[[int, int], None]) -> None:
    """Run ``fn(x0, x1)`` over x-slabs of ``_SLAB`` columns, on ``threads`` threads (the
    compiled column scans release the GIL and write disjoint slabs)."""
    slabs = [(x0, min(nx, x0 + _SLAB)) for x0 in range(0, nx, _SLAB)]
    if threads > 1 and len(slabs) > 1:
        with ThreadPoolExecutor(max_workers=threads) as ex:
            list(ex.map(lambda s: fn(*s), slabs))
    else:
        for x0, x1 in slabs:
            fn(x0, x1)


def inside_mask(state: np.ndarray, fill_window: int = 41, threads: int = 2) -> np.ndarray:
    """Solid voxels (bool, same shape as ``state``), decided column by column.

    A voxel is solid unless it is FREE, and: it is below the column's lowest return, or the
    nearest observed voxel above it is OCCUPIED (a surface continues down until observed free
    space, e.g. under an overhang). Columns without returns are solid up to the lowest top of
    the columns with returns within ``fill_window`` columns (the nearest one if none), capped
    below their own lowest FREE voxel.
    """
    # the compiled column scan (numba): loaded when a map is first finished
    from server.autonomy.mapping.map_kernels import inside_columns

    state = np.ascontiguousarray(state)
    kbot, _ = _column_extent(state, fill_window, threads)
    kbot = np.ascontiguousarray(kbot, dtype=np.int32)
    inside = np.empty(state.shape, dtype=bool)
    _over_slabs(state.shape[0], threads, lambda x0, x1: inside_columns(state, kbot, x0, x1, inside))
    return inside


class VoxelIntegrator:
    """Accumulates rays into a state grid, then computes the SDF (build a map in two steps).

    Args:
        grid: Grid placement (see :func:`grid_for_points`).
        params: Integration settings.
    """

    def __init__(self, grid: GridSpec, params: IntegratorParams) -> None:
        params.validate()
        grid.check_memory()
        self.grid = grid
        self.params = params
        self.state = np.zeros(grid.shape, dtype=np.uint8)
        # Per batch: occupied voxel ids, sum of their returns (m), number of returns.
        self._hit_lin: list[np.ndarray] = []
        self._hit_sum: list[np.ndarray] = []
        self._hit_n: list[np.ndarray] = []
        self.rays_integrated = 0
        self.rays_carved = 0
        self.timer = StageTimer()
        """Wall / CPU s of the build's stages: store, carve, then those of :meth:`finish`."""

    def add_rays(self, origins: np.ndarray, hits: np.ndarray) -> None:
        """Integrate rays from one scanner position (3,) or with per-ray origins (R, 3).

        With one scanner position, rays ending in the same voxel are carved once.

        Args:
            origins: (3,) or (R, 3) scanner origins in G (m).
            hits: (R, 3) returns in G (m).
        """
        hits = np.asarray(hits, dtype=np.float64).reshape(-1, 3)
        org = np.asarray(origins, dtype=np.float64)
        if org.shape not in ((3,), hits.shape):
            raise InvalidInput(f"origins must be (3,) or {hits.shape}, got {org.shape}")
        if not (np.all(np.isfinite(hits)) and np.all(np.isfinite(org))):
            raise InvalidInput("ray origins or returns contain NaN or inf")
        with self.timer.stage("store"):
            # the compiled voxel-id pass (numba): loaded when rays are first integrated
            from server.autonomy.mapping.map_kernels import voxel_ids

            lin, ok = voxel_ids(hits, np.asarray(self.grid.origin, dtype=np.float64),
                                self.grid.resolution_m, np.asarray(self.grid.shape, dtype=np.int64))
            lin, hits = lin[ok], hits[ok]
            self.rays_integrated += len(lin)
            first = self._store_returns(lin, hits)
            if org.ndim == 1:
                carve_o, carve_h = org[None], hits[first]  # one origin, one ray per voxel
            else:
                carve_o, carve_h = org[ok], hits
            self.rays_carved += len(carve_h)
        with self.timer.stage("carve"):
            carve_free(self.state.reshape(-1), self.grid, carve_o, carve_h, self.params)

    def _store_returns(self, lin: np.ndarray, hits: np.ndarray) -> np.ndarray:
        """Keep per-voxel sums of the returns; returns the index of one return per voxel."""
        # the compiled hash pass (numba): loaded when rays are first integrated
        from server.autonomy.mapping.map_kernels import voxel_sums

        if self.grid.voxels < 2**31 - 1:
            lin = lin.astype(np.int32)  # sorts faster; 32 instead of 40 bytes per voxel kept
        order = np.argsort(lin, kind="stable")
        u, first, n, sums = voxel_sums(lin, np.ascontiguousarray(hits, dtype=np.float64), order)
        self._hit_lin.append(u)
        self._hit_sum.append(sums)
        self._hit_n.append(n.astype(np.int32))
        return first

    def add_returns(self, hits: np.ndarray) -> None:
        """Add returns without origins (no beam carving; see ``finish(column_free_m=...)``)."""
        hits = np.asarray(hits, dtype=np.float64).reshape(-1, 3)
        if not np.all(np.isfinite(hits)):
            raise InvalidInput("returns contain NaN or inf")
        lin, ok = _linear_index(self.grid, self.grid.index_of(hits))
        self.rays_integrated += int(ok.sum())
        self._store_returns(lin[ok], hits[ok])

    def carve_columns(self, free_m: float) -> None:
        """Mark FREE the ``free_m`` above each column's top OCCUPIED voxel (no-origin clouds)."""
        nx, ny, nz = self.grid.shape
        n = int(np.ceil(free_m / self.grid.resolution_m))
        kk = np.arange(nz, dtype=np.int32)[None, None, :]
        for x0 in range(0, nx, _SLAB):
            st = self.state[x0 : x0 + _SLAB]
            occ = st == OCCUPIED
            has = occ.any(axis=2)
            ktop = (nz - 1 - np.argmax(occ[:, :, ::-1], axis=2)).astype(np.int32)
            sel = (kk > ktop[:, :, None]) & (kk <= ktop[:, :, None] + n) & has[:, :, None]
            st[sel] = FREE

    def surface_points(self, flat_state: np.ndarray) -> np.ndarray:
        """Mean return per OCCUPIED voxel, (M, 3) float64 in G (m); marks those voxels."""
        if not self._hit_lin or sum(len(x) for x in self._hit_lin) == 0:
            raise MapBuildError("no returns fell inside the map; check the cloud and the bounds")
        lin = np.concatenate(self._hit_lin)
        sums = np.concatenate(self._hit_sum)
        n = np.concatenate(self._hit_n)
        order = np.argsort(lin.astype(np.int32) if self.grid.voxels < 2**31 - 1 else lin)
        lin, sums, n = lin[order], sums[order], n[order]
        starts = np.flatnonzero(np.r_[True, lin[1:] != lin[:-1]])
        flat_state[lin[starts]] = OCCUPIED
        total = np.add.reduceat(n, starts).astype(np.float64)
        return np.add.reduceat(sums, starts, axis=0) / total[:, None]

    def finish(
        self, metadata: dict | None = None, column_free_m: float | None = None
    ) -> TerrainMap:
        """Mark returns OCCUPIED, compute the SDF and return the map (timings in metadata).

        Args:
            metadata: Copied into the map's metadata.
            column_free_m: If set (clouds without origins), the space this high above each
                column's top return is taken as observed free.
        """
        t0 = time.perf_counter()
        flat = self.state.reshape(-1)
        timer = self.timer
        with timer.stage("surface_points"):
            surf = self.surface_points(flat)
            if column_free_m is not None:
                self.carve_columns(column_free_m)
            self._hit_lin, self._hit_sum, self._hit_n = [], [], []
        window = 2 * int(round(self.params.truncation_m / self.grid.resolution_m)) + 1
        with timer.stage("inside_mask"):
            inside = inside_mask(self.state, window, self.params.threads)
        with timer.stage("edt"):
            sdf = signed_distance(
                inside,
                self.grid.resolution_m,
                self.params.truncation_m,
                threads=self.params.threads,
                zero_offset_voxels=0.0,
            )
            del inside
        tmap = TerrainMap(
            resolution_m=self.grid.resolution_m,
            origin=np.asarray(self.grid.origin),
            sdf=sdf,
            state=self.state,
            truncation_m=self.params.truncation_m,
            surface_points=surf,
            surface_normals=np.zeros_like(surf),
            metadata=dict(metadata or {}),
        )
        with timer.stage("normals"):
            g = tmap.gradient(surf)
            norm = np.linalg.norm(g, axis=1)
            g[norm < 1e-9] = (0.0, 0.0, 1.0)
            tmap.surface_normals = g / np.linalg.norm(g, axis=1, keepdims=True)
        counts = tmap.counts()
        tmap.metadata.update(
            {
                "resolution_m": self.grid.resolution_m,
                "truncation_m": self.params.truncation_m,
                "carve_m": self.params.carve_m,
                "shape": list(self.grid.shape),
                "counts": counts,
                "observed_fraction": 1.0 - counts["unobserved"] / max(1, self.state.size),
                "rays_integrated": self.rays_integrated,
                "rays_carved": self.rays_carved,
                "surface_points": int(len(surf)),
                "esdf_s": time.perf_counter() - t0,
            }
        )
        return tmap


def build_map_from_rays(
    origins: np.ndarray,
    points: np.ndarray,
    resolution_m: float = 0.05,
    truncation_m: float = 1.0,
    carve_m: float = 2.0,
    bounds_xy: tuple[float, float, float, float] | None = None,
    station_index: np.ndarray | None = None,
    metadata: dict | None = None,
) -> TerrainMap:
    """Build a TerrainMap from rays (scanner origins -> returns), all in G (m).

    Args:
        origins: (3,) one scanner position, (N, 3) one per return, or (S, 3) stations
            together with ``station_index``.
        points: (N, 3) returns.
        resolution_m: Voxel edge (m).
        truncation_m: SDF truncation (m).
        carve_m: Beam length carved free before each return (m).
        bounds_xy: (xmin, ymin, xmax, ymax) of the map (default: the returns' extent).
        station_index: (N,) index into ``origins`` (S, 3) per return.
        metadata: Copied into the map's metadata.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) == 0:
        raise MapBuildError("the point cloud is empty: nothing to build a map from")
    org = np.asarray(origins, dtype=np.float64)
    params = IntegratorParams(resolution_m, truncation_m, carve_m)
    params.validate()
    if not np.all(np.isfinite(pts)):
        raise InvalidInput("points contain NaN or inf")
    integ = VoxelIntegrator(grid_for_points(pts, params, bounds_xy), params)
    if station_index is not None:
        idx = np.asarray(station_index, dtype=np.int64)
        if org.ndim != 2 or org.shape[1] != 3 or idx.shape != (len(pts),):
            raise InvalidInput("station_index must be (N,) indices into origins (S, 3)")
        if idx.min() < 0 or idx.max() >= len(org):
            raise InvalidInput(f"station_index must lie in [0, {len(org)})")
        order = np.argsort(idx, kind="stable")
        bounds = np.searchsorted(idx[order], np.arange(len(org) + 1))
        for s in range(len(org)):
            integ.add_rays(org[s], pts[order[bounds[s] : bounds[s + 1]]])
    else:
        integ.add_rays(org, pts)
    return integ.finish(metadata)


__all__ = ["IntegratorParams", "VoxelIntegrator", "build_map_from_rays", "carve_free", "grid_for_points", "inside_mask"]
