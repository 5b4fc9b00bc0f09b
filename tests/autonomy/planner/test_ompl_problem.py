"""The OMPL leg problem: its Python adapters are freed with the problem (no leak per plan)."""

from __future__ import annotations

import gc
import weakref

import numpy as np

from server.autonomy.planner.motion import MotionChecker
from server.autonomy.planner.ompl_problem import build_leg_problem
from server.autonomy.planner.sampler import StateValidity, SurfaceSampler
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.settle import Settler
from server.autonomy.terrain_map import TerrainMap
from tests.autonomy.planner.maps import RES


def test_a_solved_leg_problem_frees_its_sampler_validity_and_checker(mild_map: TerrainMap) -> None:
    # OMPL keeps the sampler allocator in C++, out of the collector's sight: when the
    # allocator referred back to the list that kept it, every leg's adapters (and through
    # them the settle lookup and the map, ~170 MB on a 40 m site) stayed alive for good.
    settler = Settler(mild_map, DEFAULT_SPEC)
    validity = StateValidity(settler, 2)
    checker = MotionChecker(settler, 2)
    bounds = ((0.5, 0.5), (9.5, 9.5))
    sampler = SurfaceSampler(mild_map, validity, np.random.default_rng(0), perturb_m=RES,
                             bounds_xy=bounds)
    problem = build_leg_problem(bounds, (1.2, 1.2, 0.0), (3.0, 1.2, 0.0), sampler, validity,
                                checker)
    planner = problem.make_planner("abitstar")
    planner.solve(0.2)
    refs = [weakref.ref(o) for o in (validity, checker, sampler, problem.sampler)]
    assert all(r() is not None for r in refs)
    del planner, problem, validity, checker, sampler
    gc.collect()
    assert [r() is None for r in refs] == [True] * len(refs)
