"""A motion budget also caps the states a leg samples, so a search whose tree cannot grow ends.

The case (issue 16, site 2): after a keep-out a replan's start is boxed in (it cannot turn
and the pillar blocks the way ahead), every edge out of it fails, so ABIT* checks few motions
and keeps adding sample batches; the motion budget alone let it run to the wall cap (50 s).
Here: a rover in a dead-end slot it cannot turn in (``test_lattice_seed``'s slot map) with a
keep-out pillar across the slot's mouth.
"""

from __future__ import annotations

import numpy as np

from server.autonomy.planner import MotionChecker, Planner
from server.autonomy.planner.planner import SAMPLES_PER_BUDGET_MOTION
from server.autonomy.recovery import KeepOut
from tests.autonomy.planner.test_lattice_seed import SLOT_GOAL, SLOT_START, SLOT_YAW, _slot_map

BATCH = 256  # the sampler's batch: the cap is checked between OMPL's samples, a batch may overshoot


def test_a_boxed_in_start_ends_at_the_sample_cap_with_its_reason() -> None:
    planner = Planner(_slot_map())
    mouth = KeepOut(x=SLOT_START[0] + 1.3 * np.cos(SLOT_YAW), y=SLOT_START[1] + 1.3 * np.sin(SLOT_YAW),
                    radius_m=0.3, z_top_m=1.0)
    budget = 100
    path = planner.plan(SLOT_START, [SLOT_GOAL], time_s=120.0, max_motions=budget, keep_outs=(mouth,),
                        stop_at_first=True, seed=1)
    assert path.status == "failed"
    assert path.counters["motions_checked"] < budget  # the motion budget alone would not end it
    assert path.counters["states_sampled"] <= SAMPLES_PER_BUDGET_MOTION * budget + BATCH
    assert path.plan_time_s < 60.0  # far inside the wall cap
    assert "stopped growing" in path.reason and f"{SAMPLES_PER_BUDGET_MOTION} per budgeted motion" in path.reason
    # The pillar is what boxes it in: without it the rover drives out of the slot's mouth.
    out = (SLOT_START[0] + 2.0 * np.cos(SLOT_YAW), SLOT_START[1] + 2.0 * np.sin(SLOT_YAW), SLOT_YAW)
    assert MotionChecker(planner.settler, 2).check(SLOT_START, out).valid
    assert not MotionChecker(planner.settler_for((mouth,)), 2).check(SLOT_START, out).valid


def test_a_time_budget_has_no_sample_cap() -> None:
    planner = Planner(_slot_map())
    mouth = KeepOut(x=SLOT_START[0] + 1.3 * np.cos(SLOT_YAW), y=SLOT_START[1] + 1.3 * np.sin(SLOT_YAW),
                    radius_m=0.3, z_top_m=1.0)
    path = planner.plan(SLOT_START, [SLOT_GOAL], time_s=1.0, keep_outs=(mouth,), stop_at_first=True, seed=1)
    assert path.status == "failed" and "time limit of 1 s" in path.reason
