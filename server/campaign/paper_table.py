"""The paper's Table I and failure counts (paper V), to print beside our numbers.

Columns are keyed like our configurations: (map kind, goal count, number of modes). Values
are the paper's: trials, distance driven (m), rotational distance (m), failures,
disengagement rate (failures / 10 m) and average energy efficiency (kJ/m); None where the
paper prints "-".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

ConfigKey = tuple[str, str, int]
"""(map_kind "global"|"local", goal_count "single"|"multi", modes 1|2)."""

PAPER_COLUMNS: tuple[ConfigKey, ...] = (
    ("global", "single", 1),
    ("global", "single", 2),
    ("global", "multi", 1),
    ("local", "single", 1),
)
"""Table I's four configuration columns, in the paper's order."""

ERROR_CLASS = "error"
"""Our class for a trial that errored (crash, wall-clock timeout): the paper has none."""
FAILURE_CLASSES: tuple[str, ...] = ("hub snag", "overhang/vertical", "collapse", "overheating",
                                    "other", ERROR_CLASS)
"""The paper's failure classes (V), in the order reported, then ours for errored trials."""

_KIND_TO_CLASS = {
    "hub_snag": "hub snag",
    "overhang_stuck": "overhang/vertical",
    "collapse": "collapse",
    "overheating": "overheating",
}

Metric = Literal["trials", "completed", "errors", "distance_m", "rot_distance_m", "failures",
                 "rate_per_10m", "energy_kj_per_m"]


@dataclass(frozen=True)
class PaperCell:
    """One Table I entry of the paper (None where the paper prints '-')."""

    trials: int
    distance_m: float | None
    rot_distance_m: float | None
    failures: int | None
    rate_per_10m: float | None
    energy_kj_per_m: float | None

    def get(self, metric: Metric) -> float | None:
        """The paper's value of ``metric``; None where it prints '-' or reports nothing
        (completions and errors are ours only)."""
        value = getattr(self, metric, None)
        return None if value is None else float(value)


PAPER_CELLS: dict[tuple[int, ConfigKey], PaperCell] = {
    (1, ("global", "single", 1)): PaperCell(2, 33.5, 1.28, 0, 0.0, 23.3),
    (1, ("global", "single", 2)): PaperCell(2, 31.7, 1.36, 0, 0.0, 28.3),
    (1, ("local", "single", 1)): PaperCell(2, 34.5, 57.35, 0, 0.0, 39.6),
    (2, ("global", "single", 1)): PaperCell(9, 64.5, 13.4, 8, 1.24, 57.6),
    (2, ("global", "single", 2)): PaperCell(3, 32.7, 9.7, 2, 0.61, 61.5),
    (3, ("global", "single", 1)): PaperCell(13, 131.4, 141.2, 7, 0.53, 52.0),
    (3, ("global", "multi", 1)): PaperCell(7, 107.0, 57.0, 7, 0.65, 58.3),
}
"""Table I per (site, configuration); configurations the paper did not run are absent."""

PAPER_SITE_TOTALS: dict[int, PaperCell] = {
    1: PaperCell(6, 99.7, 60.0, 0, 0.0, 30.4),
    2: PaperCell(12, 97.2, 23.2, 10, 0.93, 58.6),
    3: PaperCell(20, 238.4, 207.6, 14, 0.59, 54.2),
}
"""Table I's Total / Avg. columns per site."""

PAPER_TOTAL = PaperCell(38, 435.3, None, 24, 0.64, None)
"""All 38 trials: 435.3 m, 24 failures, 0.64 failures / 10 m."""

PAPER_FAILURE_COUNTS: dict[str, int] = {
    "hub snag": 12,
    "overhang/vertical": 9,
    "collapse": 1,
    "overheating": 2,
    "other": 0,
    ERROR_CLASS: 0,
}
"""Paper V: the classes of the 24 failures (all sites)."""


def failure_class(kind: str | None) -> str:
    """The paper's class for a FailureKind value (hub_snag -> 'hub snag', ...; else 'other')."""
    return _KIND_TO_CLASS.get(str(kind or ""), "other")
