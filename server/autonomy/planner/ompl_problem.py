"""The OMPL side of one planning leg: SE(2) space, sampler, validity, motions, objective.

Building the problem (``build_leg_problem``) is separate from solving it, so tests can
inspect the pieces. The Python subclasses below are called from OMPL's C++ planners;
each one is a thin adapter over the numpy engine (SurfaceSampler, StateValidity,
MotionChecker). OMPL's own RNG is seeded by the caller (``ompl.util.RNG.setSeed``).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ompl import base as ob
from ompl import geometric as og

from server.autonomy.errors import InvalidInput
from server.autonomy.planner.motion import MotionChecker
from server.autonomy.planner.sampler import StateValidity, SurfaceSampler
from server.autonomy.planner_names import PLANNER_CLASSES


def _xyyaw(state: Any) -> tuple[float, float, float]:
    return (state.getX(), state.getY(), state.getYaw())


class _KeepAlive(list):  # type: ignore[type-arg]
    """The Python objects a leg's OMPL problem calls into (a list that can be weakly referenced)."""


class _SurfaceStateSampler(ob.StateSampler):
    """OMPL sampler over the surface cloud (see sampler.SurfaceSampler)."""

    def __init__(self, space: Any, sampler: SurfaceSampler) -> None:
        super().__init__(space)
        self._sampler = sampler

    @staticmethod
    def _set(state: Any, xyyaw: tuple[float, float, float]) -> None:
        state.setX(xyyaw[0])
        state.setY(xyyaw[1])
        state.setYaw(xyyaw[2])

    def sampleUniform(self, state: Any) -> None:  # noqa: N802 (OMPL API)
        s = self._sampler.next_valid()
        if s is None:
            x, y, yaw = self._sampler.candidates(1)
            s = (float(x[0]), float(y[0]), float(yaw[0]))
        self._set(state, s)

    def sampleUniformNear(self, state: Any, near: Any, distance: float) -> None:  # noqa: N802
        self._set(state, self._sampler.near(near.getX(), near.getY(), float(distance)))

    def sampleGaussian(self, state: Any, mean: Any, std_dev: float) -> None:  # noqa: N802
        self._set(state, self._sampler.gaussian(mean.getX(), mean.getY(), float(std_dev)))


class _MotionValidator(ob.MotionValidator):
    """OMPL motion validator: turn, straight line on the surface, turn (MotionChecker)."""

    def __init__(self, si: Any, checker: MotionChecker) -> None:
        super().__init__(si)
        self._checker = checker

    def checkMotion(self, s1: Any, s2: Any, *last_valid: Any) -> bool:  # noqa: N802
        return self._checker.evaluate(_xyyaw(s1), _xyyaw(s2))[0]


class _ModeWeightedDistance(ob.OptimizationObjective):
    """Distance weighted by mobility mode; admissible Euclidean heuristics.

    An invalid motion costs infinity, so planners that validate edges their own way
    (EIT* interpolates states itself) still obey the same motion checker.
    """

    def __init__(self, si: Any, checker: MotionChecker) -> None:
        super().__init__(si)
        self._checker = checker

    def stateCost(self, state: Any) -> Any:  # noqa: N802
        return ob.Cost(0.0)

    def motionCost(self, s1: Any, s2: Any) -> Any:  # noqa: N802
        valid, cost = self._checker.evaluate(_xyyaw(s1), _xyyaw(s2))
        return ob.Cost(cost if valid else math.inf)

    def motionCostHeuristic(self, s1: Any, s2: Any) -> Any:  # noqa: N802
        return ob.Cost(math.hypot(s1.getX() - s2.getX(), s1.getY() - s2.getY()))

    def isSymmetric(self) -> bool:  # noqa: N802
        return False


@dataclass
class LegProblem:
    """Everything OMPL needs for one start -> goal leg (kept alive together)."""

    space: Any
    si: Any
    pdef: Any
    objective: Any
    sampler: SurfaceSampler
    validity: StateValidity
    checker: MotionChecker
    keep: list[Any] = field(default_factory=list)

    def make_planner(self, name: str, settings: Mapping[str, Any] | None = None) -> Any:
        """A fresh OMPL planner of ``name`` (a key of PLANNER_CLASSES) on this problem.

        ``settings``: OMPL setter suffixes and values, e.g. ``{"SamplesPerBatch": 50}`` calls
        ``setSamplesPerBatch(50)``.

        Raises:
            InvalidInput: a setting the planner has no setter for.
        """
        cls = getattr(og, PLANNER_CLASSES[name])
        planner = cls(self.si)
        for key, value in (settings or {}).items():
            setter = getattr(planner, f"set{key}", None)
            if setter is None:
                raise InvalidInput(f"{name} has no setting {key!r} (no set{key} in OMPL's {cls.__name__})")
            setter(value)
        planner.setProblemDefinition(self.pdef)
        planner.setup()
        return planner


def build_leg_problem(
    bounds_xy: tuple[tuple[float, float], tuple[float, float]],
    start: tuple[float, float, float],
    goal: tuple[float, float, float],
    sampler: SurfaceSampler,
    validity: StateValidity,
    checker: MotionChecker,
) -> LegProblem:
    """Build the OMPL SE(2) problem of one leg (no planning happens here)."""
    (xmin, ymin), (xmax, ymax) = bounds_xy
    space = ob.SE2StateSpace()
    b = ob.RealVectorBounds(2)
    b.setLow(0, xmin)
    b.setLow(1, ymin)
    b.setHigh(0, xmax)
    b.setHigh(1, ymax)
    space.setBounds(b)
    keep = _KeepAlive()
    # OMPL holds ``alloc`` in C++, where Python's collector cannot see it: a strong
    # reference from ``alloc`` back to ``keep`` (which holds the allocator) would be a cycle
    # nothing frees, and every leg's problem (its sampler, validity, motion checker, i.e.
    # its map and settle lookup) would stay alive for good. The allocator refers to
    # ``keep`` weakly; the LegProblem owns it.
    keep_ref = weakref.ref(keep)

    def alloc(sp: Any) -> Any:
        smp = _SurfaceStateSampler(sp, sampler)
        alive = keep_ref()
        if alive is not None:
            alive.append(smp)
        return smp

    sampler_alloc = ob.StateSamplerAllocator(alloc)
    space.setStateSamplerAllocator(sampler_alloc)
    si = ob.SpaceInformation(space)
    validity_fn = ob.StateValidityCheckerFn(lambda s: validity(s.getX(), s.getY(), s.getYaw()))
    si.setStateValidityChecker(validity_fn)
    mv = _MotionValidator(si, checker)
    si.setMotionValidator(mv)
    si.setup()
    objective = _ModeWeightedDistance(si, checker)
    gx, gy = goal[0], goal[1]
    heuristic = ob.CostToGoHeuristic(lambda s, g: ob.Cost(math.hypot(s.getX() - gx, s.getY() - gy)))
    objective.setCostToGoHeuristic(heuristic)
    pdef = ob.ProblemDefinition(si)
    s_state = ob.State(space)
    g_state = ob.State(space)
    for st, v in ((s_state, start), (g_state, goal)):
        st().setX(float(v[0]))
        st().setY(float(v[1]))
        st().setYaw(float(v[2]))
    pdef.setStartAndGoalStates(s_state, g_state)
    pdef.setOptimizationObjective(objective)
    keep += [sampler_alloc, validity_fn, mv, heuristic, s_state, g_state]
    return LegProblem(space, si, pdef, objective, sampler, validity, checker, keep)
