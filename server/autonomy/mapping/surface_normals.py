"""PCA surface normals of a point cloud at a chosen scale (frames: G, metres).

For a scale much larger than the point spacing the cloud is first thinned on a grid of
``scale / 5`` (one point per cell), so each neighbourhood holds at most ~100 points and the
PCA is a fixed-size, fully vectorised computation.
"""

from __future__ import annotations

from typing import Any

import numpy as np

_BLOCK = 8192
_K = 128
_CELLS_PER_SCALE = 5.0


class NormalEstimator:
    """Cached thinned clouds and k-d trees of one surface point cloud.

    Args:
        cloud: (M, 3) surface points in G (m).
        spacing_m: Typical point spacing (m), e.g. the voxel size.
    """

    def __init__(self, cloud: np.ndarray, spacing_m: float) -> None:
        self.cloud = np.asarray(cloud, dtype=np.float64).reshape(-1, 3)
        self.spacing_m = float(spacing_m)
        self._trees: dict[float, tuple[Any, np.ndarray]] = {}

    def _tree(self, scale_m: float) -> tuple[Any, np.ndarray]:
        from scipy.spatial import cKDTree  # lazy: keeps `import server.autonomy` light

        cell = max(self.spacing_m, scale_m / _CELLS_PER_SCALE)
        key = round(cell, 9)
        if key not in self._trees:
            pts = self.cloud
            if cell > 1.5 * self.spacing_m:
                ijk = np.floor(pts / cell).astype(np.int64)
                _, first = np.unique(ijk, axis=0, return_index=True)
                pts = pts[np.sort(first)]
            self._trees[key] = (cKDTree(pts), pts)
        return self._trees[key]

    def normals(self, queries: np.ndarray, scale_m: float, reference: np.ndarray) -> np.ndarray:
        """Normals (smallest PCA axis) of the cloud points within ``scale_m`` of each query.

        Args:
            queries: (N, 3) query points in G (m).
            scale_m: Neighbourhood radius (m).
            reference: (N, 3) unit vectors the normals are oriented to agree with; also the
                answer where fewer than 3 cloud points lie within the radius.

        Returns:
            (N, 3) unit normals.
        """
        out = np.array(reference, dtype=np.float64, copy=True)
        if len(self.cloud) < 3:
            return out
        tree, pts = self._tree(scale_m)
        k = min(_K, len(pts))
        for s in range(0, len(queries), _BLOCK):
            q = queries[s : s + _BLOCK]
            dist, idx = tree.query(q, k=k, distance_upper_bound=scale_m)
            dist = dist.reshape(len(q), k)
            idx = idx.reshape(len(q), k)
            w = np.isfinite(dist)
            n = w.sum(axis=1)
            good = n >= 3
            if not good.any():
                continue
            w, idx, qg = w[good], idx[good], q[good]
            d = pts[np.minimum(idx, len(pts) - 1)] - qg[:, None, :]
            d *= w[..., None]
            cnt = n[good].astype(np.float64)
            mu = d.sum(axis=1) / cnt[:, None]
            cov = np.einsum("nki,nkj->nij", d, d) / cnt[:, None, None]
            cov -= mu[:, :, None] * mu[:, None, :]
            _, vecs = np.linalg.eigh(cov)
            nrm = vecs[:, :, 0]
            sel = np.flatnonzero(good) + s
            flip = np.sum(nrm * out[sel], axis=1) < 0
            nrm[flip] *= -1.0
            out[sel] = nrm
        return out
