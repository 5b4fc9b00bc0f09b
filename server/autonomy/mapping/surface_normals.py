"""PCA surface normals of a point cloud at a chosen scale (frames: G, metres)."""

from __future__ import annotations

from typing import Any

import numpy as np

_BLOCK = 8192


def pca_normals(
    tree: Any, cloud: np.ndarray, queries: np.ndarray, scale_m: float, reference: np.ndarray
) -> np.ndarray:
    """Normals of ``cloud`` points within ``scale_m`` of each query (smallest PCA axis).

    Args:
        tree: ``scipy.spatial.cKDTree`` built on ``cloud``.
        cloud: (M, 3) surface points in G (m).
        queries: (N, 3) query points in G (m).
        scale_m: Neighbourhood radius (m).
        reference: (N, 3) unit vectors the normals are oriented to agree with; also the
            answer where fewer than 3 cloud points lie within the radius.

    Returns:
        (N, 3) unit normals.
    """
    out = np.array(reference, dtype=np.float64, copy=True)
    for s in range(0, len(queries), _BLOCK):
        q = queries[s : s + _BLOCK]
        lists = tree.query_ball_point(q, r=scale_m, return_sorted=False)
        lens = np.fromiter((len(x) for x in lists), dtype=np.int64, count=len(lists))
        good = lens >= 3
        if not good.any():
            continue
        idx = np.concatenate([np.asarray(x, dtype=np.int64) for x, g in zip(lists, good, strict=True) if g])
        sel = np.flatnonzero(good)
        grp = np.repeat(np.arange(sel.size), lens[good])
        d = cloud[idx] - q[sel][grp]
        n = lens[good].astype(np.float64)
        mu = np.stack([np.bincount(grp, d[:, a], sel.size) for a in range(3)], axis=1) / n[:, None]
        cov = np.empty((sel.size, 3, 3))
        for a in range(3):
            for b in range(a, 3):
                v = np.bincount(grp, d[:, a] * d[:, b], sel.size) / n - mu[:, a] * mu[:, b]
                cov[:, a, b] = v
                cov[:, b, a] = v
        _, vecs = np.linalg.eigh(cov)
        nrm = vecs[:, :, 0]
        ref = out[s + sel]
        flip = np.sum(nrm * ref, axis=1) < 0
        nrm[flip] *= -1.0
        out[s + sel] = nrm
    return out
