"""Per-tick record of a mission (truth, estimate, contacts, active plan) and its scoring.

Truth comes from the simulator and is used for metrics only. Two wheel-contact RMSEs pool
the distance from each executed contact to the planned contact track of the same wheel
(``server.autonomy.metrics.wheel_contact_rmse`` matching):

- the traverse RMSE (``rmse_wheel_contact_traverse_m``): every tick once a plan exists,
  against the latest plan made by then, so the ticks stopped, backing off or recovering
  count too;
- the tracking-only RMSE (``rmse_wheel_contact_m``, also ``rmse_wheel_contact_tracking_m``):
  only the ticks where a plan was being tracked (steer, drive, reached), against that plan.
  It leaves out the ticks where the rover is off its plan, so it flatters; it is kept beside
  the traverse RMSE under its own name.

``goal_check`` scores arrival on the truth: a goal counts only when the true pose came
within the goal tolerance (the last one: where the true pose ended), with the localizer's
error there reported beside it (``truth_verdict``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from server.autonomy.metrics import (
    TrialMetrics,
    compute_trial_metrics,
    disengagement_rate_per_10m,
    energy_efficiency_kj_per_m,
    point_to_polyline_distance,
    rotational_distance,
    translational_distance,
)
from server.autonomy.path import Mode, PlannedPath
from server.autonomy.rover_io import GroundTruth
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.transforms import Pose
from server.mission.columns import Columns

MODE_CODE = {Mode.PASSIVE: 0, Mode.ACTIVE: 1}
"""The ``mode`` column's code of each mobility mode."""
TRACKING_PHASES = frozenset({"steer", "drive", "reached"})
GOAL_MISSED = "goal_missed"
"""Failure class of a mission the navigator completed on its estimate while the true pose
ended outside the goal tolerance (the paper's classes count it as "other")."""


def truth_verdict(status: str, arrival: dict[str, Any], n_goals: int, failures: int,
                  failure_class: str | None, message: str) -> tuple[str, int, str | None, str]:
    """(status, failures, failure_class, message) with completion judged on the truth.

    A mission the navigator completed (on its estimate) whose true pose did not reach every
    goal (``MissionRecord.goal_check``'s ``reached_by_truth``) is failed, class
    ``GOAL_MISSED``, one more disengagement (an operator would drive it the rest of the
    way). ``arrival`` gains ``completed_by_estimate``. Anything else passes through.
    """
    arrival["completed_by_estimate"] = status == "completed"
    if status != "completed" or arrival["reached_by_truth"] >= n_goals:
        return status, failures, failure_class, message
    k = int(arrival["reached_by_truth"])
    err = arrival["goal_errors_truth_m"][k] if k < len(arrival["goal_errors_truth_m"]) else math.nan
    return ("failed", failures + 1, GOAL_MISSED,
            f"the navigator reached goal {k + 1} of {n_goals} on its estimate, but the true "
            f"pose came no closer than {err:.2f} m (tolerance {arrival['goal_tolerance_m']:g} m)")


class MissionRecord:
    """Accumulates one sample per control tick, as columns (``server.mission.columns``).

    The per-tick fields read as arrays: ``t_s`` (N,), ``truth_xyz`` (N, 3), ``truth_yaw``
    (N,), ``estimate_xyz`` (N, 3), ``contacts`` (N, 4, 3), ``plan_index`` (N,) (index into
    plans, -1 when not tracking), ``plan_latest`` (N,) (the latest plan made by then, -1
    before any), ``planned_wheel4_z`` (N,) (NaN when none); ``track`` is
    the list of truth Poses, built when asked for.
    """

    def __init__(self) -> None:
        f8 = np.float64
        self._cols = Columns({"t_s": ((), f8), "truth_xyz": ((3,), f8), "truth_q": ((4,), f8),
                              "truth_yaw": ((), f8), "estimate_xyz": ((3,), f8),
                              "contacts": ((4, 3), f8), "plan_index": ((), np.int64),
                              "plan_latest": ((), np.int64), "planned_wheel4_z": ((), f8),
                              "energy_j": ((), f8), "mode": ((), np.int8)})
        self._distance_m = 0.0  # running sum of the truth track's steps (m)
        self._segments = [0]  # first tick of each driven segment (an intervention starts one)

    def __len__(self) -> int:
        return len(self._cols)

    def add(self, truth: GroundTruth, estimate: Pose, phase: str, plans: list[PlannedPath],
            nearest_index: int, energy_j: float = 0.0, mode: Mode | str = Mode.PASSIVE) -> float | None:
        """Record one tick; returns the planned wheel-4 contact z at the nearest path pose.

        ``energy_j`` is the eq. (2) joint energy so far (J), ``mode`` the mode driven."""
        pose = truth.world_from_rover
        xyz = pose.position
        if len(self._cols) and self._segments[-1] != len(self._cols):
            self._distance_m += float(np.linalg.norm(xyz - self._cols.last("truth_xyz")))
        tracking = phase in TRACKING_PHASES and len(plans) > 0
        z4 = None
        if tracking and plans[-1].poses:
            i = min(max(nearest_index, 0), len(plans[-1].poses) - 1)
            z4 = float(plans[-1].poses[i].contacts_world[3, 2])
        self._cols.append(t_s=float(truth.t_s), truth_xyz=xyz,
                          truth_q=(pose.qw, pose.qx, pose.qy, pose.qz), truth_yaw=pose.yaw,
                          estimate_xyz=estimate.position, contacts=truth.contacts_world,
                          plan_index=len(plans) - 1 if tracking else -1,
                          plan_latest=len(plans) - 1, planned_wheel4_z=np.nan if z4 is None else z4,
                          energy_j=float(energy_j), mode=MODE_CODE[Mode(mode)])
        return z4

    @property
    def t_s(self) -> np.ndarray:
        return self._cols.view("t_s")

    @property
    def truth_xyz(self) -> np.ndarray:
        return self._cols.view("truth_xyz")

    @property
    def truth_yaw(self) -> np.ndarray:
        return self._cols.view("truth_yaw")

    @property
    def estimate_xyz(self) -> np.ndarray:
        return self._cols.view("estimate_xyz")

    @property
    def contacts(self) -> np.ndarray:
        return self._cols.view("contacts")

    @property
    def plan_index(self) -> np.ndarray:
        return self._cols.view("plan_index")

    @property
    def plan_latest(self) -> np.ndarray:
        return self._cols.view("plan_latest")

    @property
    def planned_wheel4_z(self) -> np.ndarray:
        return self._cols.view("planned_wheel4_z")

    @property
    def energy_j(self) -> np.ndarray:
        return self._cols.view("energy_j")

    @property
    def mode(self) -> np.ndarray:
        return self._cols.view("mode")

    @property
    def track(self) -> list[Pose]:
        """Truth poses of R in G, one per tick (built on each call)."""
        xyz, q = self._cols.view("truth_xyz"), self._cols.view("truth_q")
        return [Pose(*map(float, p), *map(float, r)) for p, r in zip(xyz, q, strict=True)]

    def break_track(self) -> None:
        """The rover was lifted and set down (an operator's intervention): the next tick
        starts a new driven segment, and the jump is not driven distance or turning."""
        if len(self._cols) and self._segments[-1] != len(self._cols):
            self._segments.append(len(self._cols))

    def distance_m(self) -> float:
        """Distance driven so far along the truth track (m), kept as a running sum: the
        telemetry asks for it twice a second, and re-summing the whole track made each
        call O(ticks)."""
        return self._distance_m

    def contact_rmse(self, plans: list[PlannedPath], traverse: bool = False) -> float | None:
        """Pooled RMSE of executed vs planned (same wheel) contacts (m): over the tracking
        ticks against the plan tracked (default), or with ``traverse`` over every tick
        once a plan exists, against the latest plan then."""
        idx = np.asarray(self.plan_latest if traverse else self.plan_index, dtype=int)
        if len(idx) == 0 or not np.any(idx >= 0):
            return None
        exe = self.contacts
        sq: list[np.ndarray] = []
        for k in np.unique(idx[idx >= 0]):
            planned = np.array([pp.contacts_world for pp in plans[int(k)].poses])
            if len(planned) == 0:
                continue
            sel = exe[idx == k]
            for w in range(4):
                sq.append(point_to_polyline_distance(sel[:, w], planned[:, w]) ** 2)
        if not sq:
            return None
        return float(np.sqrt(np.concatenate(sq).mean()))

    def metrics(self, spec: RoverSpec, plans: list[PlannedPath], energy_j: float,
                failures: int, recoveries: int, raw_events: int, plan_time_s: float,
                completed: bool) -> TrialMetrics:
        m = compute_trial_metrics(
            spec, self.t_s, self.truth_xyz, self.truth_yaw, None, None, energy_j, failures, recoveries,
            raw_events, plan_time_s, completed)
        m.rmse_wheel_contact_m = self.contact_rmse(plans)
        if len(self._segments) > 1:  # sum the driven segments, not the operator's lifts
            cuts = [*self._segments, len(self)]
            parts = [slice(a, b) for a, b in zip(cuts[:-1], cuts[1:], strict=True) if b > a]
            m.distance_m = sum(translational_distance(self.truth_xyz[sl]) for sl in parts)
            m.rot_distance_m = sum(rotational_distance(self.truth_yaw[sl], spec.footprint_array[0])
                                   for sl in parts)
            m.energy_kj_per_m = energy_efficiency_kj_per_m(energy_j, m.distance_m)
            m.disengagement_rate_per_10m = disengagement_rate_per_10m(failures, m.distance_m) \
                if (failures == 0 or m.distance_m > 0) else None
        return m

    def goal_check(self, goals: list[tuple[float, float]], tolerance_m: float,
                   reached: int) -> dict[str, Any]:
        """Arrival judged on the truth, for the ``reached`` goals the navigator counted.

        Goal k < last counts when the true track came within ``tolerance_m`` of it; the
        last goal when the true pose ended within it. Returns (m, JSON-able):
        ``goal_errors_truth_m`` (per counted goal: the closest the true track came; the
        last: the final distance), ``goal_error_truth_m`` (the last counted one's),
        ``estimate_error_at_goal_m`` (|estimate - truth| in xy at the end),
        ``reached_by_truth`` (goals counted that the truth confirms, in order) and
        ``goal_tolerance_m``.
        """
        truth = np.asarray(self.truth_xyz, dtype=float).reshape(-1, 3)[:, :2]
        est = np.asarray(self.estimate_xyz, dtype=float).reshape(-1, 3)[:, :2]
        errors: list[float] = []
        confirmed = 0
        for k in range(min(reached, len(goals))):
            g = np.asarray(goals[k], dtype=float)
            last = k == len(goals) - 1
            d = float(np.linalg.norm(truth[-1] - g)) if last and len(truth) else (
                float(np.min(np.linalg.norm(truth - g, axis=1))) if len(truth) else math.inf)
            errors.append(d)
            if d <= tolerance_m and confirmed == k:
                confirmed += 1
        est_err = float(np.linalg.norm(est[-1] - truth[-1])) if len(truth) else None
        return {"goal_errors_truth_m": errors,
                "goal_error_truth_m": errors[-1] if errors else None,
                "estimate_error_at_goal_m": est_err, "reached_by_truth": confirmed,
                "goal_tolerance_m": float(tolerance_m)}

    def trace(self) -> dict[str, Any]:
        """Arrays for figures (see server/campaign/mission_figures.py)."""
        return {
            "t_s": self.t_s.copy(),
            "truth_xyz": self.truth_xyz.copy(),
            "truth_yaw": self.truth_yaw.copy(),
            "estimate_xyz": self.estimate_xyz.copy(),
            "contacts": self.contacts.copy(),
            "planned_wheel4_z": self.planned_wheel4_z.copy(),
            "plan_index": self.plan_index.astype(int),
            "energy_j": self.energy_j.copy(),
            "mode": self.mode.astype(int),
        }
