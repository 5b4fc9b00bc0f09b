"""Judge sampled motions twice: the planner's verdict and the physics' outcome, per mode.

``evaluate_samples`` works on a site and its map in this process (tests, one worker);
``run_job`` is the picklable trial function the campaign backends run in a child process for
one chunk of samples (``ConservatismJob``): it rebuilds the seeded site and loads its cached
map, so a chunk's rows do not depend on which worker or backend ran it.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from server.autonomy.path import Mode
from server.autonomy.rover_spec import DEFAULT_SPEC, RoverSpec
from server.autonomy.settle import Settler
from server.autonomy.transforms import matrix_to_rpy
from server.campaign.conservatism.outcome import SEVERE, OutcomeThresholds, classify_outcome
from server.campaign.conservatism.sampler import MotionSample
from server.campaign.conservatism.verdict import MODES, mode_checkers, planner_verdict
from server.sim.motion_run import run_motion
from server.sim.site import Site
from server.sim.site_map import load_or_build_site_map
from server.sim.sites import generate_site


@dataclass(frozen=True)
class ConservatismJob:
    """A chunk of samples for one child process (the backends read ``trial_id`` and
    ``wall_timeout_s``, as of a campaign trial).

    Attributes:
        trial_id: "chunk<k>", sortable.
        wall_timeout_s: Wall-clock limit of the chunk (s).
        site_id, site_seed, size_m: The generated site (and its cached map).
        samples: The chunk's samples (``MotionSample.to_dict()``).
        sim_seeds: Simulator seed per sample, same order.
        settled_start: Set the rover down in the planner's settled tilt (else level).
    """

    trial_id: str
    wall_timeout_s: float
    site_id: int
    site_seed: int
    size_m: float
    samples: tuple[dict[str, Any], ...]
    sim_seeds: tuple[int, ...]
    settled_start: bool = True


def settled_tilt(settler: Settler, sample: MotionSample) -> tuple[float, float] | None:
    """(roll, pitch) of the planner's settled start (rad), or None where the start does not
    settle (the simulator then sets the rover down level)."""
    res = settler.settle(np.array([sample.start_xy[0]]), np.array([sample.start_xy[1]]),
                         np.array([sample.heading_rad]))
    if not bool(res.ok[0]):
        return None
    roll, pitch, _ = matrix_to_rpy(res.world_from_rover[0, :3, :3])
    return float(roll), float(pitch)


def evaluate_samples(site: Site, terrain_map: Any, samples: Sequence[MotionSample], sim_seeds: Sequence[int],
                     spec: RoverSpec = DEFAULT_SPEC, modes: Sequence[str] = MODES,
                     settled_start: bool = True) -> list[dict[str, Any]]:
    """One row per (sample, mode): the sample, the planner's verdict and the driven outcome.

    With ``settled_start`` the simulated rover is set down at the planner's settled roll and
    pitch where the start settles (``start_placed`` "settled"), else level ("level")."""
    settler = Settler(terrain_map, spec)
    checkers = mode_checkers(settler)
    thresholds = OutcomeThresholds.of(spec)
    rows: list[dict[str, Any]] = []
    for sample, sim_seed in zip(samples, sim_seeds, strict=True):
        tilt = settled_tilt(settler, sample) if settled_start else None
        for mode in modes:
            v = planner_verdict(checkers[mode], sample)
            t0 = time.perf_counter()
            driven = run_motion(site, spec, sample.start_xy, sample.end_xy, Mode(mode), seed=int(sim_seed),
                                start_tilt_rad=tilt)
            run = driven.to_dict()
            outcome = classify_outcome(run, thresholds)
            rows.append({
                "index": sample.index, "stratum": sample.stratum, "hazard": sample.hazard,
                **{f"has_{c}": bool(f) for c, f in sample.hazards.items()},
                "mode": mode, "start_x": sample.start_xy[0], "start_y": sample.start_xy[1],
                "end_x": sample.end_xy[0], "end_y": sample.end_xy[1],
                "length_m": round(sample.length_m, 4), "heading_rad": round(sample.heading_rad, 5),
                "accepted": v.accepted, "reason": v.reason, "detail": v.detail, "code": v.code,
                "failing_pose": v.pose, "cost": v.cost if v.accepted else None,
                "outcome": outcome, "clean": outcome == "clean", "severe": outcome in SEVERE,
                "sim_seed": int(sim_seed), "wall_s": round(time.perf_counter() - t0, 3),
                **{k: run[k] for k in ("progress_m", "reached", "lateral_m", "sim_s", "peak_tilt_deg",
                                       "hub_contact_s", "hub_contact_at_start", "max_wheel_lift_m",
                                       "wheel_lift_s", "collapses", "start_tilt_deg")},
                "start_placed": "level" if tilt is None else "settled",
                "monitor_kinds": ";".join(driven.monitor_kinds),
                "trace": driven.trace,
            })
    return rows


def run_job(job: ConservatismJob) -> dict[str, Any]:
    """Trial function of one chunk: rows of ``evaluate_samples`` on the job's seeded site."""
    site = generate_site(job.site_id, job.site_seed, job.size_m)
    tmap = load_or_build_site_map(job.site_id, job.site_seed, job.size_m)
    samples = [MotionSample.from_dict(d) for d in job.samples]
    return {"rows": evaluate_samples(site, tmap, samples, job.sim_seeds, settled_start=job.settled_start)}
