"""Warm starts: seed a leg's search with a known path (e.g. the previous or a one-mode plan).

A warm-start path is a sequence of SE(2) states from the leg's start to its goal (the
poses of a ``PlannedPath`` or (x, y, yaw) tuples). Its first and last states are replaced
by the leg's exact start and goal, and every motion between consecutive states is
re-checked with the leg's own ``MotionChecker`` (so a passive-only path is accepted by a
two-mode search, but a two-mode path is rejected by a one-mode search when it holds an
active pose). A valid seed becomes the leg's incumbent solution at t = 0: the sampler is
restricted to its informed set, its states are handed to the planner as its first
samples, and the planner's own result replaces it only if it costs less.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from server.autonomy.errors import InvalidInput
from server.autonomy.planner.motion import MotionChecker

State = tuple[float, float, float]


def seed_states(warm_start: Any, start: State, goal: State, max_end_gap_m: float = 0.05) -> list[State]:
    """The seed's states with its ends snapped to the leg's start and goal.

    Args:
        warm_start: A ``PlannedPath`` (its poses are used) or a sequence of (x, y, yaw).
        start, goal: The leg's start and goal states (m, m, rad) in G.
        max_end_gap_m: The seed must begin and end within this distance of start and goal.

    Raises:
        InvalidInput: fewer than two states, or ends that do not match the leg.
    """
    if hasattr(warm_start, "poses"):
        states = [(float(p.pose.x), float(p.pose.y), float(p.pose.yaw)) for p in warm_start.poses]
    else:
        states = [(float(s[0]), float(s[1]), float(s[2])) for s in warm_start]
    if len(states) < 2:
        raise InvalidInput("warm_start must hold at least two states (start ... goal)")
    for label, a, b in (("start", states[0], start), ("goal", states[-1], goal)):
        gap = ((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2) ** 0.5
        if gap > max_end_gap_m:
            raise InvalidInput(f"warm_start {label} ({a[0]:.2f}, {a[1]:.2f}) is {gap:.2f} m from the leg's "
                               f"{label} ({b[0]:.2f}, {b[1]:.2f}); give a path between the same endpoints")
    return [start, *states[1:-1], goal]


def chain_cost(states: Sequence[State], checker: MotionChecker) -> float | None:
    """Total cost of the motions between consecutive states, or None if one is invalid."""
    total = 0.0
    for a, b in zip(states[:-1], states[1:], strict=True):
        valid, cost = checker.evaluate(a, b)
        if not valid:
            return None
        total += cost
    return total
