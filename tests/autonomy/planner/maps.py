"""Small synthetic heightfields for planner tests (salt mounds on flat ground)."""

from __future__ import annotations

import numpy as np

RES = 0.05


def bumpy_heights(size_m: float, seed: int, count: int, smooth: bool = False) -> np.ndarray:
    """Flat ground with ``count`` salt mounds 0.15-0.9 m high.

    ``smooth=False``: domes (a vertical rim, so each is a wall the wheels cannot climb);
    ``smooth=True``: cos^2 mounds half as high and four times as wide (0.08-0.45 m): most
    are slopes the wheels climb with active suspension, the steepest are faces.
    """
    n = int(round(size_m / RES)) + 1
    rng = np.random.default_rng(seed)
    x = np.arange(n) * RES
    xx, yy = np.meshgrid(x, x, indexing="ij")
    h = np.zeros((n, n))
    for _ in range(count):
        cx, cy = rng.uniform(1.5, size_m - 1.5, 2)
        r, top = rng.uniform(0.3, 0.8), rng.uniform(0.15, 0.9)
        d2 = ((xx - cx) ** 2 + (yy - cy) ** 2) / r**2
        if smooth:
            bump = 0.5 * top * np.cos(0.125 * np.pi * np.sqrt(np.minimum(d2, 16.0))) ** 2
        else:
            bump = top * np.sqrt(np.clip(1 - d2, 0, None))
        h = np.maximum(h, bump)
    return h
