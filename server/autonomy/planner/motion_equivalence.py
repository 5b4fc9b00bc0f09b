"""Equivalence of the fast motion checks with the reference checker, on random motions.

``random_motions`` draws motions like the ones a planner asks: a start that settles (drawn on
the map's surface points, perturbed, random yaw) and an end at a uniform distance of at
most ``max_length_m`` with a random yaw, half of them ends that settle too (so that valid motions are common), all
from one seed. ``compare`` runs each motion through ``MotionChecker.verdict`` (the compiled
kernel the planners use) and ``MotionChecker.check_reference`` (today's numpy checker) and
lists every disagreement: a false accept (fast valid, reference invalid) or a false reject.
``scripts/motion_equivalence.py`` runs it on site maps (docs/benchmarks.md).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from server.autonomy.planner.motion import MotionChecker


@dataclass
class Disagreement:
    """One motion the two checkers judge differently."""

    start: tuple[float, float, float]
    end: tuple[float, float, float]
    fast_valid: bool
    fast_failure: str
    reference_failure: str
    fast_cost: float
    reference_cost: float


@dataclass
class Equivalence:
    """Outcome of ``compare`` over ``motions`` motions."""

    motions: int
    reference_valid: int
    false_accepts: list[Disagreement] = field(default_factory=list)
    false_rejects: list[Disagreement] = field(default_factory=list)
    max_cost_error: float = 0.0
    fast_s: float = 0.0
    reference_s: float = 0.0

    def summary(self) -> dict[str, float | int]:
        return {"motions": self.motions, "reference_valid": self.reference_valid,
                "false_accepts": len(self.false_accepts), "false_rejects": len(self.false_rejects),
                "max_cost_error": self.max_cost_error,
                "fast_motions_per_s": self.motions / self.fast_s if self.fast_s else 0.0,
                "reference_motions_per_s": self.motions / self.reference_s if self.reference_s else 0.0}


def random_motions(checker: MotionChecker, n: int, seed: int, max_length_m: float = 5.0,
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) starts and (n, 3) ends (x, y, yaw in G) of random motions (see module docstring)."""
    lk = checker.settler.lookup
    pts = np.asarray(getattr(checker.settler.map, "surface_points", np.zeros((0, 3))), dtype=float)
    rng = np.random.default_rng(seed)
    lo, hi = lk.bounds_min[:2], lk.bounds_max[:2]
    starts: list[np.ndarray] = []
    ends: list[np.ndarray] = []
    want_valid_end = n // 2
    while sum(len(s) for s in starts) < n:
        m = 4 * n
        if len(pts):
            xy = pts[rng.integers(0, len(pts), m), :2] + rng.normal(0.0, lk.resolution_m, (m, 2))
        else:
            xy = rng.uniform(lo, hi, (m, 2))
        yaw = rng.uniform(-np.pi, np.pi, m)
        ok = checker.settler.settle(xy[:, 0], xy[:, 1], yaw).ok
        s = np.column_stack([xy, yaw])[ok]
        length = rng.uniform(0.0, max_length_m, len(s))
        ang = rng.uniform(-np.pi, np.pi, len(s))
        e = np.column_stack([s[:, 0] + length * np.cos(ang), s[:, 1] + length * np.sin(ang),
                             rng.uniform(-np.pi, np.pi, len(s))])
        e[:, :2] = np.clip(e[:, :2], lo, hi)
        end_ok = checker.settler.settle(e[:, 0], e[:, 1], e[:, 2]).ok
        take_valid = np.flatnonzero(end_ok)[:want_valid_end]
        want_valid_end -= take_valid.size
        take_any = np.flatnonzero(~end_ok)
        keep = np.sort(np.concatenate([take_valid, take_any]))
        starts.append(s[keep])
        ends.append(e[keep])
    return np.concatenate(starts)[:n], np.concatenate(ends)[:n]


def compare(checker: MotionChecker, starts: np.ndarray, ends: np.ndarray) -> Equivalence:
    """Judge every motion with ``verdict`` and ``check_reference``; the disagreements."""
    n = len(starts)
    fast = []
    t0 = time.perf_counter()
    for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
        fast.append(checker.verdict(tuple(a), tuple(b)))
    fast_s = time.perf_counter() - t0
    out = Equivalence(motions=n, reference_valid=0, fast_s=fast_s)
    t0 = time.perf_counter()
    for (a, b), (ok, cost, why) in zip(zip(starts.tolist(), ends.tolist(), strict=True), fast, strict=True):
        ref = checker.check_reference(tuple(a), tuple(b))
        out.reference_valid += int(ref.valid)
        if ok and ref.valid:
            out.max_cost_error = max(out.max_cost_error, abs(cost - ref.cost))
        elif ok != ref.valid:
            d = Disagreement(tuple(a), tuple(b), ok, why, ref.failure, cost, ref.cost)
            (out.false_accepts if ok else out.false_rejects).append(d)
    out.reference_s = time.perf_counter() - t0
    return out
