"""Learning the energy per metre of each mobility mode, per terrain class where data allows.

From driven segments (``_segments``) of training runs: the feature thresholds are the
medians of each feature over the driven distance (so each bin holds about half of it; the
modes' distances pooled), and
each (mode, class) gets the ratio estimate sum(energy) / sum(distance) (J/m, eq. 2) over its
segments, with a seeded bootstrap interval over segments. A (mode, class) is supported when
it has at least ``LearnConfig.min_segments`` segments, ``min_distance_m`` of distance and
``min_runs`` runs; an unsupported class takes its parent's estimate (the class one level
coarser: nodules dropped, then roughness, then slope; level 0 is the mode over all terrain).
A mode without support even at level 0 cannot be learned (``ModeCostModelError``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from server.autonomy.energy_model._classes import (
    FEATURES,
    LEVELS,
    TerrainFeatureConfig,
    class_at_level,
    class_name,
    classify,
)
from server.autonomy.energy_model._model import ClassCost, ModeCostModel
from server.autonomy.energy_model._segments import Segments
from server.autonomy.errors import ModeCostModelError

MODE_NAMES = ("passive", "active")


@dataclass(frozen=True)
class LearnConfig:
    """Support rule and bootstrap of the learner."""

    min_segments: int = 8
    min_distance_m: float = 8.0
    min_runs: int = 2
    bootstrap: int = 300
    seed: int = 21

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _stats(seg: Segments, sel: np.ndarray, rng: np.random.Generator, reps: int) -> dict[str, Any]:
    d, e = seg.distance_m[sel], seg.energy_j[sel]
    n = int(sel.sum())
    out: dict[str, Any] = {"segments": n, "distance_m": round(float(d.sum()), 3),
                           "runs": len(set(seg.run[sel].tolist()))}
    if n == 0:
        return {**out, "j_per_m": None, "ci90_j_per_m": None, "segment_std_j_per_m": None}
    boot = []
    for _ in range(reps):
        k = rng.integers(0, n, n)
        boot.append(e[k].sum() / d[k].sum())
    lo, hi = np.percentile(boot, [5, 95])
    return {**out, "j_per_m": float(e.sum() / d.sum()), "ci90_j_per_m": [float(lo), float(hi)],
            "segment_std_j_per_m": float(np.std(e / d))}


def learn_mode_costs(seg: Segments, feature_config: TerrainFeatureConfig | None = None,
                     config: LearnConfig | None = None,
                     provenance: dict[str, Any] | None = None,
                     thresholds: np.ndarray | None = None) -> ModeCostModel:
    """The mode-cost model of the segments (see module docstring); ``thresholds`` (3,) fixes
    the class thresholds (e.g. another model's, to compare like with like) instead of the
    medians.

    Raises:
        ModeCostModelError: no segment at all, or a mode with too little data at level 0.
    """
    cfg = config or LearnConfig()
    fcfg = feature_config or TerrainFeatureConfig()
    seen = ~np.isnan(seg.features).any(axis=1)
    if not seen.any():
        raise ModeCostModelError("no driven segment on observed terrain in the runs: run the "
                                 "training campaign (`rover campaign run modecost-train`) first")
    w = seg.distance_m[seen]
    if thresholds is None:
        thresholds = np.array([_weighted_median(seg.features[seen, f], w) for f in range(3)])
    code = classify(seg.features, thresholds)
    rng = np.random.default_rng(cfg.seed)
    support: list[dict[str, Any]] = []
    est: dict[tuple[int, int, int], tuple[float, bool]] = {}  # (mode, level, class) -> (J/m, ok)
    for mode, name in enumerate(MODE_NAMES):
        for level in range(LEVELS + 1):
            lc = class_at_level(code, level)
            for c in sorted({int(v) for v in np.unique(lc[seen])}):
                sel = (seg.mode == mode) & (lc == c)
                s = _stats(seg, sel, rng, cfg.bootstrap)
                ok = (s["segments"] >= cfg.min_segments and s["distance_m"] >= cfg.min_distance_m
                      and s["runs"] >= cfg.min_runs)
                est[(mode, level, c)] = (s["j_per_m"] if s["j_per_m"] is not None else np.nan, ok)
                support.append({"mode": name, "level": level, "class": c,
                                "name": class_name(c, level), "supported": ok, **s})
        if not est.get((mode, 0, 0), (np.nan, False))[1]:
            s0 = next(s for s in support if s["mode"] == name and s["level"] == 0)
            raise ModeCostModelError(
                f"too little {name}-mode driving to learn its cost: {s0['segments']} segments, "
                f"{s0['distance_m']:.1f} m in {s0['runs']} runs (need {cfg.min_segments}, "
                f"{cfg.min_distance_m:g} m, {cfg.min_runs} runs); add runs that drive it")
    costs: list[ClassCost] = []
    for c in range(2 ** LEVELS):
        per_mode: list[tuple[float, int]] = []
        for mode in range(2):
            for level in range(LEVELS, -1, -1):
                val, ok = est.get((mode, level, int(class_at_level(c, level))), (np.nan, False))
                if ok:
                    per_mode.append((float(val), level))
                    break
        costs.append(ClassCost(c, class_name(c), per_mode[0][0], per_mode[1][0],
                               per_mode[0][1], per_mode[1][1]))
    overall = (float(est[(0, 0, 0)][0]), float(est[(1, 0, 0)][0]))
    return ModeCostModel(
        thresholds=dict(zip(FEATURES, (float(t) for t in thresholds), strict=True)),
        feature_config=fcfg.to_dict(), classes=tuple(costs), overall_j_per_m=overall,
        support=tuple(support), learn_config=cfg.to_dict(), provenance=dict(provenance or {}))


def _weighted_median(v: np.ndarray, w: np.ndarray) -> float:
    """The distance-weighted median, halfway between the samples on either side of half
    the weight (so two separated groups of equal weight split at the gap's middle)."""
    order = np.argsort(v)
    vs, cw = v[order], np.cumsum(w[order])
    k = int(np.searchsorted(cw, 0.5 * cw[-1]))
    return float(vs[k] if k == 0 else 0.5 * (vs[k - 1] + vs[k]))
