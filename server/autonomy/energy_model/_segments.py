"""Driven segments of a mission trace: the unit the mode-cost learner averages over.

A trace is the mission record's per-tick (or downsampled) columns: sim time, truth position,
yaw, eq. (2) joint energy so far and the mode driven (``server.mission.record``). It is cut
into segments of about ``SegmentConfig.length_m`` of driven distance, each in one mode; a
segment's energy is the eq. (2) energy spent over its steps, its class the terrain class
under most of its distance. Idle steps (the rover neither moves nor turns: planning, a
thermal hold) belong to no segment: the planner's choice of mode does not change them. A
step longer than ``jump_m`` (an operator lifting the rover) ends a segment and is dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from server.autonomy.energy_model._classes import FeatureGrid
from server.autonomy.errors import InvalidInput


@dataclass(frozen=True)
class SegmentConfig:
    """Segmentation (m, m/s, rad/s)."""

    length_m: float = 1.0
    min_length_m: float = 0.3
    idle_speed_mps: float = 0.01
    idle_turn_rad_s: float = 0.02
    jump_m: float = 0.5


@dataclass(frozen=True)
class RunTrace:
    """One mission's trace and where it came from.

    Attributes:
        run_id: The trial id (campaign) or another unique name.
        seed, site_id: The mission's seed and site.
        commit: The code commit that ran the mission (its energy model).
        t_s, xyz, yaw, energy_j, mode: (N,), (N, 3), (N,), (N,), (N,) columns (s, m, rad,
            J so far, 0 passive / 1 active).
    """

    run_id: str
    seed: int
    site_id: int
    commit: str
    t_s: np.ndarray
    xyz: np.ndarray
    yaw: np.ndarray
    energy_j: np.ndarray
    mode: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.t_s)
        shapes = {"xyz": np.shape(self.xyz), "yaw": np.shape(self.yaw),
                  "energy_j": np.shape(self.energy_j), "mode": np.shape(self.mode)}
        if np.shape(self.xyz) != (n, 3) or any(s != (n,) for k, s in shapes.items() if k != "xyz"):
            raise InvalidInput(f"run {self.run_id}: trace columns disagree in length ({n} times, "
                               f"shapes {shapes})")


@dataclass(frozen=True)
class Segments:
    """Segments of one or more runs, as columns.

    Attributes:
        run: (S,) index into ``runs``; mode (S,) 0/1; distance_m, energy_j (S,);
        features: (S, 3) distance-weighted mean features under the segment (NaN: unobserved).
    """

    runs: tuple[str, ...]
    run: np.ndarray
    mode: np.ndarray
    distance_m: np.ndarray
    energy_j: np.ndarray
    features: np.ndarray

    @staticmethod
    def concat(parts: list[Segments]) -> Segments:
        runs: list[str] = []
        cols: list[list[np.ndarray]] = [[], [], [], [], []]
        for p in parts:
            cols[0].append(p.run + len(runs))
            runs += p.runs
            for c, v in zip(cols[1:], (p.mode, p.distance_m, p.energy_j, p.features), strict=True):
                c.append(v)
        if not parts:
            return Segments((), np.zeros(0, int), np.zeros(0, int), np.zeros(0), np.zeros(0),
                            np.zeros((0, 3)))
        return Segments(tuple(runs), *(np.concatenate(c) for c in cols))


def run_segments(trace: RunTrace, grid: FeatureGrid, config: SegmentConfig | None = None) -> Segments:
    """The segments of one run on the feature grid of its map (see module docstring)."""
    cfg = config or SegmentConfig()
    t, xyz = np.asarray(trace.t_s, float), np.asarray(trace.xyz, float)
    e, mode = np.asarray(trace.energy_j, float), np.asarray(trace.mode, int)
    yaw = np.asarray(trace.yaw, float)
    if len(t) < 2:
        return Segments.concat([])
    dt = np.diff(t)
    if (dt <= 0).any():
        raise InvalidInput(f"run {trace.run_id}: trace times must increase")
    step = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
    turn = np.abs((np.diff(yaw) + np.pi) % (2 * np.pi) - np.pi)
    de = np.diff(e)
    m = mode[1:]  # the mode driven over step k is the one recorded at its end
    idle = (step / dt < cfg.idle_speed_mps) & (turn / dt < cfg.idle_turn_rad_s)
    mid = 0.5 * (xyz[1:, :2] + xyz[:-1, :2])
    feats = grid.at(mid)
    out: list[tuple[int, float, float, np.ndarray]] = []
    acc_d, acc_e, acc_f, cur = 0.0, 0.0, np.zeros(3), -1

    def close() -> None:
        if acc_d >= cfg.min_length_m:
            out.append((cur, acc_d, acc_e, acc_f / acc_d))

    for k in range(len(step)):
        if step[k] > cfg.jump_m or (m[k] != cur and cur >= 0):
            close()
            acc_d, acc_e, acc_f, cur = 0.0, 0.0, np.zeros(3), -1
            if step[k] > cfg.jump_m:
                continue
        if idle[k]:
            continue
        cur = int(m[k])
        acc_d += step[k]
        acc_e += de[k]
        acc_f = acc_f + feats[k] * step[k]
        if acc_d >= cfg.length_m:
            close()
            acc_d, acc_e, acc_f, cur = 0.0, 0.0, np.zeros(3), -1
    close()
    if not out:
        return Segments.concat([])
    return Segments((trace.run_id,), np.zeros(len(out), int), np.array([o[0] for o in out]),
                    np.array([o[1] for o in out]), np.array([o[2] for o in out]),
                    np.array([o[3] for o in out]).reshape(-1, 3))
