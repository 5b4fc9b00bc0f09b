"""From stored trial records to Table I numbers (paper IV metrics), per site and configuration.

Definitions (paper IV and Table I, checked against its printed numbers):

* distance, rotational distance, failures: sums over a cell's trials (m, m, count);
* disengagement rate of a cell: failures / distance x 10 (fail / 10 m);
* average energy efficiency of a cell: mean over its trials of each trial's eq. (2) kJ/m
  (the paper's site averages 30.4 / 58.6 / 54.2 kJ/m are trial means of its cells);
* a site's average rate is the mean of its cells' rates, the campaign's average rate is the
  trial-weighted mean of the cells' rates (how the paper's 0.93, 0.59 and 0.64 come out);
  the pooled rate (all failures / all distance) is reported beside it.

Failure classes are an observer's (``server.mission.failure_truth``): an event's
``kind_truth`` and a result's ``failure_class_truth`` when the world told them (the
simulator does, for a stuck wheel: hub snag only if a hub touched), else the monitor's kind.

A "failure" is a disengagement: a failure event that recovery did not clear (MissionResult
metrics["failures"]). Raw failure events (recovered or not) are counted separately.

Errored trials (a crash, a wall-clock timeout, or run_mission status "error") stay in every
table: they count as trials, as errors (the "error" class), and each as one failure event
and one disengagement (a trial that did not run to its end needed the operator), with no
distance (the child process that drove it is gone). Leaving them out would flatter every
rate and every completion count.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from server.campaign.paper_table import ERROR_CLASS, FAILURE_CLASSES, ConfigKey, failure_class
from server.campaign.trials import TrialRecord

MIN_DISTANCE_M = 0.5
"""Below this distance (m) a rate per 10 m or an energy per metre is not computed ('-'):
a rover that settled and never drove has millimetres of jitter, which would blow them up."""


@dataclass(frozen=True)
class TrialRow:
    """One trial, flattened for tables and CSV (distances m, energy kJ/m, times s)."""

    trial_id: str
    cell: str
    site_name: str
    site_id: int
    map_kind: str
    goal_count: str
    modes: int
    recovery: bool
    seed: int
    state: str
    status: str
    distance_m: float
    rot_distance_m: float
    failures: int
    recoveries: int
    raw_events: int
    energy_kj_per_m: float
    rmse_wheel_contact_m: float
    failure_class: str
    raw_event_classes: tuple[str, ...]
    wall_s: float
    sim_s: float
    error: str
    failure_kind: str = ""
    """The failure monitor's kind that ended a failed trial (``failure_class`` is its paper
    class), e.g. "no_progress"; "" when none."""
    rmse_traverse_m: float = math.nan
    """Wheel-contact RMSE over the whole traverse (m; ``rmse_wheel_contact_m`` is the
    tracking-only one); NaN in results from before it."""
    goal_error_truth_m: float = math.nan
    """Distance of the true pose from the last goal counted reached (m); NaN if none."""
    estimate_error_at_goal_m: float = math.nan
    """|estimate - truth| in xy where the trial ended (m)."""
    goal_redraws: int | None = None
    """Drawn goal sets rejected before the trial's (they did not connect to the start;
    ``goal_check``); None for fixed goals or results from before the check."""
    intervention_classes: tuple[str, ...] = ()
    """The paper's class of each failure an operator's simulated intervention cleared."""
    event_kinds: tuple[str, ...] = ()
    """The failure monitor's kind of every raw failure event, in order."""
    interventions: int | None = None
    """Simulated operator interventions (recovery OFF with the paper's semantics: the
    rover set down past each failure and driven on); None in results from before them."""

    @property
    def config(self) -> ConfigKey:
        return (self.map_kind, self.goal_count, self.modes)

    @property
    def counted(self) -> bool:
        """True if the trial ran to completed / failed / cancelled (its metrics exist);
        False for an error, which the tables count as an error (see the module docstring)."""
        return self.state == "done" and self.status != "error"

    @property
    def errored(self) -> bool:
        return not self.counted


def _num(d: dict[str, Any], key: str) -> float:
    v = d.get(key)
    try:
        return float(v) if v is not None else math.nan
    except (TypeError, ValueError):
        return math.nan


def trial_row(rec: TrialRecord) -> TrialRow:
    """Flatten one record (a MissionResult.to_dict() in rec.result, or an error)."""
    t = rec.trial
    r = rec.result or {}
    events = r.get("events") or []
    failures = int(r.get("failures") or 0)
    status = str(r.get("status", "error")) if rec.state == "done" else "error"
    error = rec.error or (str(r.get("message", "")) if status == "error" else "")
    return TrialRow(
        trial_id=t.trial_id, cell=t.cell, site_name=t.site_name, site_id=t.site_id,
        map_kind=t.map_kind, goal_count=t.goal_count, modes=t.modes, recovery=t.recovery,
        seed=t.seed, state=rec.state, status=status,
        distance_m=_num(r, "distance_m"), rot_distance_m=_num(r, "rot_distance_m"),
        failures=failures, recoveries=int(r.get("recoveries") or 0), raw_events=len(events),
        energy_kj_per_m=_num(r, "energy_kj_per_m"),
        rmse_wheel_contact_m=_num(r, "rmse_wheel_contact_m"),
        failure_class=failure_class(r.get("failure_class_truth") or r.get("failure_class"))
        if failures and status != "completed"
        else "",
        intervention_classes=tuple(failure_class(e.get("kind"))
                                   for e in r.get("intervention_events") or []),
        raw_event_classes=tuple(failure_class(e.get("kind_truth") or e.get("kind"))
                                for e in events),
        wall_s=rec.wall_s, sim_s=_num(r, "sim_s"), error=(error or "").strip(),
        failure_kind=str(r.get("failure_class") or "") if failures else "",
        interventions=None if r.get("interventions") is None else int(r["interventions"]),
        event_kinds=tuple(str(e.get("kind") or "") for e in events),
        goal_redraws=None if r.get("goal_redraws") is None else int(r["goal_redraws"]),
        rmse_traverse_m=_num(r, "rmse_wheel_contact_traverse_m"),
        goal_error_truth_m=_num(r, "goal_error_truth_m"),
        estimate_error_at_goal_m=_num(r, "estimate_error_at_goal_m"),
    )


def _mean(values: Iterable[float]) -> float:
    v = [x for x in values if math.isfinite(x)]
    return sum(v) / len(v) if v else math.nan


@dataclass
class CellStats:
    """Table I numbers of a group of trials (a cell, a site or everything).

    ``trials`` counts every trial, errors included; ``failures`` and ``raw_events`` count
    each error as one (module docstring); ``distance_m`` sums the trials that ran.
    """

    trials: int = 0
    completed: int = 0
    errors: int = 0
    distance_m: float = 0.0
    rot_distance_m: float = 0.0
    failures: int = 0
    raw_events: int = 0
    recoveries: int = 0
    energy_kj_per_m: float = math.nan
    rmse_wheel_contact_m: float = math.nan
    rmse_traverse_m: float = math.nan
    failure_classes: dict[str, int] = field(default_factory=dict)
    raw_event_classes: dict[str, int] = field(default_factory=dict)

    @property
    def rate_per_10m(self) -> float:
        """Pooled disengagement rate: failures / distance x 10 (NaN with no distance)."""
        return 10.0 * self.failures / self.distance_m if self.distance_m >= MIN_DISTANCE_M \
            else math.nan

    @property
    def raw_rate_per_10m(self) -> float:
        """Raw failure events (recovered or not) per 10 m."""
        return 10.0 * self.raw_events / self.distance_m if self.distance_m >= MIN_DISTANCE_M \
            else math.nan


def cell_stats(rows: Sequence[TrialRow]) -> CellStats:
    """Sum and average ``rows``: every trial counts, an error as one failure (see above)."""
    s = CellStats(failure_classes=dict.fromkeys(FAILURE_CLASSES, 0),
                  raw_event_classes=dict.fromkeys(FAILURE_CLASSES, 0))
    counted = [r for r in rows if r.counted]
    s.errors = len(rows) - len(counted)
    s.trials = len(rows)
    s.completed = sum(r.status == "completed" for r in counted)
    s.distance_m = sum(r.distance_m for r in counted if math.isfinite(r.distance_m))
    s.rot_distance_m = sum(r.rot_distance_m for r in counted if math.isfinite(r.rot_distance_m))
    s.failures = sum(r.failures for r in counted) + s.errors
    s.raw_events = sum(r.raw_events for r in counted) + s.errors
    s.failure_classes[ERROR_CLASS] += s.errors
    s.raw_event_classes[ERROR_CLASS] += s.errors
    s.recoveries = sum(r.recoveries for r in counted)
    s.energy_kj_per_m = _mean(r.energy_kj_per_m for r in counted
                              if r.distance_m >= MIN_DISTANCE_M)
    s.rmse_wheel_contact_m = _mean(r.rmse_wheel_contact_m for r in counted)
    s.rmse_traverse_m = _mean(r.rmse_traverse_m for r in counted)
    for r in counted:
        # each intervention cleared one failure of its class; the rest ended the trial
        for c in r.intervention_classes:
            s.failure_classes[c] += 1
        rest = r.failures - len(r.intervention_classes)
        if rest > 0:
            s.failure_classes[r.failure_class or "other"] += rest
        for c in r.raw_event_classes:
            s.raw_event_classes[c] += 1
    return s


def site_average_rate(cells: Sequence[CellStats]) -> float:
    """The paper's site 'Avg.' rate: the mean of its cells' rates."""
    return _mean(c.rate_per_10m for c in cells if c.trials)


def site_average_energy(rows: Sequence[TrialRow]) -> float:
    """The paper's site 'Avg.' energy efficiency: the mean over all its trials (kJ/m)."""
    return _mean(r.energy_kj_per_m for r in rows if r.counted and r.distance_m >= MIN_DISTANCE_M)


def weighted_average_rate(cells: Sequence[CellStats]) -> float:
    """The paper's campaign rate: the trial-weighted mean of cell rates."""
    pairs = [(c.trials, c.rate_per_10m) for c in cells if c.trials and math.isfinite(c.rate_per_10m)]
    n = sum(w for w, _ in pairs)
    return sum(w * r for w, r in pairs) / n if n else math.nan
