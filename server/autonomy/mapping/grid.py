"""Voxel grid geometry shared by the map builders: placement, memory estimate, indexing.

A grid has its voxel (0, 0, 0) centred at ``origin`` (G, metres) and cubic voxels of
``resolution_m``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from server.autonomy.errors import MapBuildError

# Bytes held per voxel while a map is built: sdf float32, state uint8, inside bool, plus
# the per-tile EDT scratch (amortised).
BUILD_BYTES_PER_VOXEL = 7.0


def available_memory_bytes() -> int:
    """MemAvailable from /proc/meminfo (falls back to total physical memory)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))


@dataclass(frozen=True)
class GridSpec:
    """Placement of a voxel grid: origin (3,) voxel-(0,0,0) centre in G, shape, voxel edge."""

    origin: tuple[float, float, float]
    shape: tuple[int, int, int]
    resolution_m: float

    @classmethod
    def covering(
        cls, lo: np.ndarray, hi: np.ndarray, resolution_m: float
    ) -> GridSpec:
        """Smallest grid whose voxel centres span the box [lo, hi] (G, m), z snapped to res."""
        lo = np.asarray(lo, dtype=np.float64)
        hi = np.asarray(hi, dtype=np.float64)
        org = lo.copy()
        org[2] = math.floor(lo[2] / resolution_m) * resolution_m
        n = np.floor((hi - org) / resolution_m + 1e-9).astype(np.int64) + 1
        n = np.maximum(n, 2)
        return cls(
            (float(org[0]), float(org[1]), float(org[2])),
            (int(n[0]), int(n[1]), int(n[2])),
            float(resolution_m),
        )

    @property
    def voxels(self) -> int:
        return int(np.prod(np.asarray(self.shape, dtype=np.int64)))

    def check_memory(self, max_bytes: int | None = None) -> None:
        """Raise MapBuildError if building this grid would not fit in memory."""
        need = self.voxels * BUILD_BYTES_PER_VOXEL
        have = available_memory_bytes() if max_bytes is None else max_bytes
        if need > 0.8 * have:
            nx, ny, nz = self.shape
            raise MapBuildError(
                f"resolution {self.resolution_m} m needs a {nx} x {ny} x {nz} voxel grid, about "
                f"{need / 1e9:.1f} GB to build, but only {have / 1e9:.1f} GB is available; "
                "use a coarser resolution or a smaller area"
            )

    def index_of(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) int64 voxel indices of points (nearest centre); may lie outside the grid."""
        org = np.asarray(self.origin)
        return np.floor((points - org) / self.resolution_m + 0.5).astype(np.int64)

    def centres_z(self) -> np.ndarray:
        """(nz,) voxel-centre heights (m)."""
        return self.origin[2] + self.resolution_m * np.arange(self.shape[2])
