"""Trial functions for the runner tests (module-level so 'spawn' children can import them).

``random_walk_trial`` is a small seeded computation shaped like a mission result: a rover
random walk whose distance, turning and energy follow from the trial seed, so determinism,
resume and backend parity can be checked without the simulator.
"""

from __future__ import annotations

import os
import signal
import time
from typing import Any

import numpy as np

from server.campaign.trials import TrialConfig


def random_walk_trial(trial: TrialConfig) -> dict[str, Any]:
    """A seeded 200-step planar random walk; distances in m, energy in kJ/m."""
    rng = np.random.default_rng(trial.seed)
    steps = rng.normal(0.1, 0.02, size=200) * (1.0 + 0.1 * trial.modes)
    yaw_steps = rng.normal(0.0, 0.05, size=200) * (3.0 if trial.map_kind == "local" else 1.0)
    distance = float(np.sum(np.abs(steps)))
    rot = float(np.sum(np.abs(yaw_steps)) * 0.9)
    events = [
        {"kind": "hub_snag", "t_s": float(i), "x": 0.0, "y": 0.0}
        for i in np.flatnonzero(rng.random(200) < 0.01)
    ]
    failed = bool(events) and not trial.recovery
    return {
        "status": "failed" if failed else "completed",
        "distance_m": distance,
        "rot_distance_m": rot,
        "rmse_wheel_contact_m": float(rng.uniform(0.05, 0.15)),
        "failures": 1 if failed else 0,
        "recoveries": 0 if failed else len(events),
        "energy_kj_per_m": float(20.0 + 10.0 * trial.site_id + rng.normal(0.0, 1.0)),
        "failure_class": "hub_snag" if failed else None,
        "events": events,
        "wall_s": 0.0,
        "sim_s": 200.0,
        "pid": os.getpid(),
        "omp_threads": os.environ.get("OMP_NUM_THREADS"),
    }


def raising_trial(trial: TrialConfig) -> dict[str, Any]:
    """Raises on odd replicates, else behaves like random_walk_trial."""
    if trial.replicate % 2 == 1:
        raise RuntimeError(f"planner exploded on {trial.trial_id}")
    return random_walk_trial(trial)


def segfault_trial(trial: TrialConfig) -> dict[str, Any]:
    """Kills its own process with SIGSEGV on replicate 0 (like an ompl crash)."""
    if trial.replicate == 0:
        print("about to crash", flush=True)
        os.kill(os.getpid(), signal.SIGSEGV)
    return random_walk_trial(trial)


def hanging_trial(trial: TrialConfig) -> dict[str, Any]:
    """Never returns on site "hang" (the runner must kill it at wall_timeout_s)."""
    if trial.site_name == "hang":
        time.sleep(3600)
    return random_walk_trial(trial)


def not_a_dict_trial(trial: TrialConfig) -> dict[str, Any]:
    return [trial.seed]  # type: ignore[return-value]
