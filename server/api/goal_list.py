"""The operator's goal list, shared by every client (REST, console, other browsers).

Goals are (x m, y m, optional yaw rad) in the world frame G. Each change bumps ``version``
so readers can tell that the list moved without comparing it.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

from server.autonomy.errors import InvalidInput


@dataclass(frozen=True)
class Goal:
    """A goal position in G (m) with an optional heading (rad)."""

    x: float
    y: float
    yaw_rad: float | None = None

    def __post_init__(self) -> None:
        vals = (self.x, self.y) + (() if self.yaw_rad is None else (self.yaw_rad,))
        if not all(math.isfinite(v) for v in vals):
            raise InvalidInput(f"goal ({self.x}, {self.y}, yaw {self.yaw_rad}) has a NaN or "
                               "infinite value; give finite metres and radians")

    def as_tuple(self) -> tuple[float, ...]:
        return (self.x, self.y) if self.yaw_rad is None else (self.x, self.y, self.yaw_rad)


class GoalList:
    """A thread-safe ordered list of goals with a change counter.

    Args:
        max_goals: Most goals the list may hold.
    """

    def __init__(self, max_goals: int) -> None:
        self.max_goals = max_goals
        self._lock = threading.Lock()
        self._goals: list[Goal] = []
        self._version = 0

    def snapshot(self) -> tuple[list[Goal], int]:
        """(a copy of the goals, version)."""
        with self._lock:
            return list(self._goals), self._version

    def add(self, goal: Goal, index: int | None = None) -> int:
        """Insert ``goal`` at ``index`` (default: the end); returns the new version."""
        with self._lock:
            if len(self._goals) >= self.max_goals:
                raise InvalidInput(f"the goal list is full ({self.max_goals} goals); remove one "
                                   "or clear the list first")
            if index is None:
                self._goals.append(goal)
            else:
                if not 0 <= index <= len(self._goals):
                    raise InvalidInput(f"insert index {index} is outside 0..{len(self._goals)}")
                self._goals.insert(index, goal)
            self._version += 1
            return self._version

    def remove(self, index: int) -> int:
        with self._lock:
            if not 0 <= index < len(self._goals):
                raise InvalidInput(f"no goal at index {index}; the list has "
                                   f"{len(self._goals)} goals (indices 0..{len(self._goals) - 1})")
            del self._goals[index]
            self._version += 1
            return self._version

    def reorder(self, order: list[int]) -> int:
        """Reorder so the new i-th goal is the old ``order[i]`` (a permutation)."""
        with self._lock:
            n = len(self._goals)
            if sorted(order) != list(range(n)):
                raise InvalidInput(f"order {order} is not a permutation of 0..{n - 1} "
                                   f"(the list has {n} goals)")
            self._goals = [self._goals[i] for i in order]
            self._version += 1
            return self._version

    def replace(self, goals: list[Goal]) -> int:
        with self._lock:
            if len(goals) > self.max_goals:
                raise InvalidInput(f"{len(goals)} goals given; at most {self.max_goals} allowed")
            self._goals = list(goals)
            self._version += 1
            return self._version

    def clear(self) -> int:
        return self.replace([])
