"""Synthetic traces with a known energy per metre by mode and terrain, for the learner tests."""

from __future__ import annotations

import numpy as np

from server.autonomy.energy_model import FeatureGrid, RunTrace

J_PER_M = {0: 100.0, 1: 400.0}
"""Base energy per metre of passive (0) and active (1) driving (J/m)."""
SLOPE_FACTOR, ROUGH_FACTOR = 1.5, 1.25
"""The energy per metre is times these on the high-slope (x >= 10 m) and rough (y >= 5 m) halves."""
IDLE_W = 50.0
"""Power while standing still (J/s): the learner must leave it out."""


def feature_grid() -> FeatureGrid:
    """20 m x 10 m at 0.1 m: slope 2 deg for x < 10, 12 deg beyond; roughness 1 cm and 0.1
    nodules/m^2 for y < 5, 5 cm and 0.8 beyond (so the nodule bin follows the roughness bin)."""
    x = np.arange(201) * 0.1
    y = np.arange(101) * 0.1
    xx, yy = np.meshgrid(x, y, indexing="ij")
    rng = np.random.default_rng(3)
    slope = np.where(xx >= 10.0, 12.0, 2.0) + rng.uniform(-0.2, 0.2, xx.shape)
    rough = np.where(yy >= 5.0, 0.05, 0.01)
    nod = np.where(yy >= 5.0, 0.8, 0.1)
    return FeatureGrid(0.0, 0.0, 0.1, np.stack([slope, rough, nod]))


def rate(mode: int, x: float, y: float) -> float:
    """The true energy per metre (J/m) at (x, y) in ``mode``."""
    return J_PER_M[mode] * (SLOPE_FACTOR if x >= 10.0 else 1.0) * (ROUGH_FACTOR if y >= 5.0 else 1.0)


def drive(run_id: str, mode: int, y: float, seed: int = 1, speed: float = 0.1, dt: float = 0.5,
          idle_s: float = 20.0) -> RunTrace:
    """A straight drive along x from 1 to 19 m at ``y``, pausing ``idle_s`` at x = 5 m."""
    t, xs, e = [0.0], [1.0], [0.0]
    while xs[-1] < 19.0 - 1e-9:
        if abs(xs[-1] - 5.0) < 1e-9 and idle_s > 0:  # standing: energy without distance
            for _ in range(int(idle_s / dt)):
                t.append(t[-1] + dt)
                xs.append(xs[-1])
                e.append(e[-1] + IDLE_W * dt)
        x1 = round(xs[-1] + speed * dt, 9)
        t.append(t[-1] + dt)
        e.append(e[-1] + rate(mode, 0.5 * (xs[-1] + x1), y) * (x1 - xs[-1]))
        xs.append(x1)
    n = len(t)
    xyz = np.column_stack([xs, np.full(n, y), np.full(n, 0.7)])
    return RunTrace(run_id, seed, 1, "abc123", np.array(t), xyz, np.zeros(n), np.array(e),
                    np.full(n, mode))
