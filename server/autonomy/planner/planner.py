"""``Planner``: OMPL (ABIT* by default) over settled rover poses, goal after goal.

``Planner(map, spec).plan(start, goals, ...)`` checks the start and goals, then plans each
leg (start -> goal 1 -> goal 2 ...) with its own OMPL problem for ``time_s`` seconds (or
until the first solution with ``stop_at_first``) and joins the legs into one
``PlannedPath`` of settled SE(3) poses with modes and body-height windows.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from ompl import base as ob
from ompl import util as ou

from server.autonomy.energy_model import ModeCostGrid, ModeCostModel
from server.autonomy.energy_model.terrain_features import learned_cost_grid
from server.autonomy.errors import InvalidInput
from server.autonomy.mode_policy import DEFAULT_MODES, DEFAULT_SINGLE_MODE, ModePolicy
from server.autonomy.path import PathPose, PlannedPath, polyline_length_m
from server.autonomy.planner.endpoints import settle_endpoint
from server.autonomy.planner.goal_reach import reach_for
from server.autonomy.planner.lattice_seed import LatticeGraphs, lattice_seed
from server.autonomy.planner.motion import MotionChecker, MotionConfig
from server.autonomy.planner.ompl_problem import build_leg_problem
from server.autonomy.planner.sampler import StateValidity, SurfaceSampler
from server.autonomy.planner.stand_layer import stand_layer_for
from server.autonomy.planner.warm_start import chain_cost, seed_states
from server.autonomy.planner_names import DEFAULT_PLANNER, PLANNER_CLASSES
from server.autonomy.rover_spec import DEFAULT_SPEC, RoverSpec
from server.autonomy.settle import SettleConfig, Settler
from server.autonomy.settle_types import MODE_BY_CODE
from server.autonomy.transforms import Pose, wrap_angle

SAMPLES_PER_BUDGET_MOTION = 10
"""With a motion budget (``max_motions``), a leg also ends once it has drawn this many
candidate states per budgeted motion check. ABIT* draws 2-7 per motion it checks on the site-2
and site-3 legs it solves or exhausts (docs/benchmarks.md, issue 16 session 10); a search whose
tree cannot grow (a replan start boxed in after a keep-out: every edge out of it fails, so few
motions are checked) keeps adding batches instead: 50,000 samples and 210 motion checks in 8 s,
and the replan ran to the 50 s wall cap. The cap keeps that budget deterministic too."""


@dataclass
class LegOutcome:
    """One solved leg: OMPL states, status, timings and history (leg-relative times)."""

    states: list[tuple[float, float, float]]
    exact: bool
    first_solution_s: float | None
    plan_time_s: float
    history: list[tuple[float, float]]
    motions_to_first: int | None = None
    motions: int = 0
    lattice: str = ""  # what the lattice fallback did ("" when not tried)
    samples: int = 0  # candidate states drawn
    sample_cap: int | None = None  # the leg's cap on them (``SAMPLES_PER_BUDGET_MOTION``)


class Planner:
    """Plans rover paths on one TerrainMap.

    Args:
        terrain_map: The TerrainMap (G frame, z up).
        spec: Rover numbers.
        motion_config: Motion discretisation (5 cm lines, 0.1 rad turns by default).
        waypoint_spacing_m: Spacing of the returned path poses along straight segments (m);
            segment ends are always kept.
        active_sample_keep: Fraction of valid active-suspension samples the sampler keeps
            (see ``SurfaceSampler``; 1 = uniform over the valid surface).
        informed_sampling: After each better solution of a leg, draw samples directly from
            its informed set (``SurfaceSampler.restrict_to_informed``); False samples the
            whole surface throughout (OMPL then rejects the samples that cannot help).
        use_stand_layer: Sample only near ground where the rover stands at some heading (the
            map's ``stand_layer``, built once per map or loaded from its cache folder).
        planner_settings: Per planner name, OMPL settings (``LegProblem.make_planner``),
            e.g. ``{"abitstar": {"SamplesPerBatch": 50}}``; none by default.

    Attribute ``on_progress`` (None by default): called as ``on_progress(leg, cost)`` each time
    a leg's best solution improves while it plans (leg index from 0; cost in the planner's
    units), e.g. to show planning progress live.
    """

    def __init__(
        self,
        terrain_map: Any,
        spec: RoverSpec = DEFAULT_SPEC,
        motion_config: MotionConfig | None = None,
        settle_config: SettleConfig | None = None,
        waypoint_spacing_m: float = 0.25,
        active_sample_keep: float = 1.0,
        informed_sampling: bool = True,
        use_stand_layer: bool = True,
        planner_settings: dict[str, dict[str, Any]] | None = None,
    ) -> None:
        self.active_sample_keep = float(active_sample_keep)
        self.informed_sampling = bool(informed_sampling)
        self.use_stand_layer = bool(use_stand_layer)
        self.planner_settings = dict(planner_settings or {})
        self.map = terrain_map
        self.spec = spec
        self.settler = Settler(terrain_map, spec, settle_config)
        self.motion_config = motion_config or MotionConfig()
        self.waypoint_spacing_m = float(waypoint_spacing_m)
        lk = self.settler.lookup
        self.bounds_xy = ((float(lk.bounds_min[0]), float(lk.bounds_min[1])),
                          (float(lk.bounds_max[0]), float(lk.bounds_max[1])))
        # Kept for ``lattice_fallback`` replans: the whole map's graph, stored with the map.
        self.lattice_graphs = LatticeGraphs(bounds_xy=self.bounds_xy)
        self.on_progress: Callable[[int, float], None] | None = None
        self._leg = 0  # the leg being solved, for on_progress
        self._keep_out_settler: Settler | None = None
        self._cost_grids: dict[int, tuple[ModeCostModel, ModeCostGrid]] = {}

    def cost_grid(self, model: ModeCostModel) -> ModeCostGrid:
        """The per-cell mode weights of ``model`` on this Planner's map (built once per model)."""
        hit = self._cost_grids.get(id(model))
        if hit is None or hit[0] is not model:
            hit = (model, learned_cost_grid(model, self.map))
            self._cost_grids[id(model)] = hit
        return hit[1]

    def plan(
        self,
        start: Sequence[float],
        goals: Sequence[Sequence[float]],
        planner: str = DEFAULT_PLANNER,
        time_s: float = 5.0,
        modes: int = DEFAULT_MODES,
        stop_at_first: bool = False,
        seed: int = 0,
        allow_partial: bool = False,
        warm_start: Any = None,
        single_mode: str = DEFAULT_SINGLE_MODE,
        lattice_fallback: bool = False,
        max_motions: int | None = None,
        keep_outs: Sequence[Any] = (),
        lattice_first: bool = False,
        mode_costs: ModeCostModel | None = None,
    ) -> PlannedPath:
        """Plan start (x, y, yaw) -> goals [(x, y[, yaw]), ...], leg by leg.

        Args:
            start: (x, y, yaw) in G (m, m, rad).
            goals: Goals in order; a goal without a yaw takes the settleable yaw closest to
                the direction of arrival.
            planner: One of PLANNER_CLASSES (abitstar, bitstar, aitstar, eitstar, rrtstar, rrtconnect).
            time_s: Planning time per leg (s).
            modes: 2 = passive and active suspension; 1 = one mode, ``single_mode``.
            stop_at_first: End each leg at its first solution.
            seed: Seeds OMPL's RNG and the numpy sampler.
            allow_partial: On failure return the best approximate path (status "approximate").
            warm_start: A known path start -> goal (a ``PlannedPath`` or (x, y, yaw) states;
                one goal only). If its motions check under these modes it is the incumbent
                solution at t = 0 and seeds the search (``warm_start.py``); the result
                never costs more. An invalid seed is ignored.
            single_mode: The mode of a ``modes=1`` plan: "passive" (locked limbs only; poses
                that need active suspension are invalid) or "active" (active suspension
                throughout, as in the paper's single-mode trials); see ``ModePolicy``.
            lattice_fallback: When a leg finds no exact solution in ``time_s``, search the
                0.5 m traversability grid for one (``lattice_seed.py``) and solve the leg
                again seeded with it. That adds the grid search (building the grid over the
                query's box, then maybe the whole map: up to about 30 s on a 40 m map, once
                per Planner, see ``LatticeGraphs``) and another ``time_s`` at most. For
                maze-like terrain (walls the wheels cannot climb), where long sampled
                motions rarely pass.
            max_motions: End each leg's search once it has checked this many motions (a
                budget that does not depend on machine speed, so the same seed plans the
                same path on a loaded machine; ``time_s`` still caps it). None: time only.
            lattice_first: Search the 0.5 m grid before the planner, and seed each leg with
                its path (the planner then only improves on it; with ``stop_at_first`` it
                returns it). A leg the grid does not connect is planned as without it. Fast
                once the map's graph is held (``lattice_store``), else it builds it first.
            keep_outs: Keep-out pillars (``recovery.KeepOut``) this plan avoids, as if written
                into the map (``apply_keep_outs``), applied as a local patch of this
                Planner's grids and layers (``settler_for``): no map copy, no rebuilt lookup,
                stand layer or lattice graph.
            mode_costs: A learned mode-cost model (``energy_model``): each pose's cost
                weight is its mode's on the terrain class under it (the map's grid is built
                once per Planner and model). None: the fixed ``active_suspension_cost_weight``.

        Raises:
            InvalidInput: bad planner name, time, modes or goal list.
            OutsideMap: start or a goal outside the map.
            GoalNotTraversable: start or a goal cannot be settled.
        """
        if planner not in PLANNER_CLASSES:
            raise InvalidInput(f"unknown planner {planner!r}; choose one of {sorted(PLANNER_CLASSES)}")
        if not (np.isfinite(time_s) and time_s > 0):
            raise InvalidInput(f"time_s must be a positive number of seconds, got {time_s}")
        if max_motions is not None and not int(max_motions) >= 1:
            raise InvalidInput(f"max_motions must be a positive count or None, got {max_motions}")
        ModePolicy.from_modes(modes, single_mode)  # InvalidInput on a bad modes / single_mode
        if len(start) != 3:
            raise InvalidInput(f"start must be (x, y, yaw), got {tuple(start)}")
        if not goals or any(len(g) not in (2, 3) for g in goals):
            raise InvalidInput("goals must be a non-empty list of (x, y) or (x, y, yaw)")
        if warm_start is not None and len(goals) != 1:
            raise InvalidInput("warm_start needs exactly one goal (it seeds a single leg)")
        settler = self.settler_for(keep_outs)
        ou.setLogLevel(ou.LOG_NONE)
        ou.RNG.setSeed(int(seed) + 1)
        validity = StateValidity(settler, modes, single_mode=single_mode)
        checker = MotionChecker(settler, modes, self.motion_config, single_mode=single_mode,
                                cost_grid=None if mode_costs is None else self.cost_grid(mode_costs))
        layer = stand_layer_for(settler) if self.use_stand_layer else None
        policy = validity.policy
        sampler = SurfaceSampler(self.map, validity, np.random.default_rng(seed),
                                 perturb_m=self.settler.lookup.resolution_m, bounds_xy=self.bounds_xy,
                                 active_keep=self.active_sample_keep,
                                 keep_xy=None if layer is None else lambda x, y: layer.near_standable(x, y, policy))
        settles0 = settler.settles
        sx, sy, syaw = (float(v) for v in start)
        syaw = float(wrap_angle(syaw))  # OMPL's SO(2) holds [-pi, pi): a start at yaw +pi fails at once
        endpoints = [(sx, sy, settle_endpoint(validity, "start", sx, sy, syaw, syaw))]
        reach = reach_for(self.lattice_graphs, validity, checker, endpoints[0])  # a refused goal's hint
        for i, g in enumerate(goals):
            gx, gy = float(g[0]), float(g[1])
            px, py, _ = endpoints[-1]
            hint = float(np.arctan2(gy - py, gx - px))
            gyaw = float(wrap_angle(float(g[2]))) if len(g) == 3 else None
            endpoints.append((gx, gy, settle_endpoint(validity, f"goal {i + 1}", gx, gy, gyaw, hint,
                                                      start_xy=(sx, sy), reach=reach)))

        legs: list[LegOutcome] = []
        for i in range(len(goals)):
            a, b = endpoints[i], endpoints[i + 1]
            self._leg = i
            leg = LegOutcome([], False, None, 0.0, [])
            if lattice_first and warm_start is None:  # the grid's path seeds the leg's search
                leg = self._lattice_retry(leg, a, b, planner, time_s, stop_at_first, allow_partial,
                                          sampler, validity, checker, free_yaw=len(goals[i]) == 2,
                                          max_motions=max_motions)
                if leg.exact:
                    endpoints[i + 1] = leg.states[-1]
            if not leg.exact:
                spent, tried = leg.plan_time_s, leg.lattice
                leg = self._solve_leg(a, b, planner, time_s, stop_at_first, allow_partial,
                                      sampler, validity, checker, warm_start, max_motions)
                leg.plan_time_s += spent
                leg.lattice = tried
            if not leg.exact and lattice_fallback and not lattice_first:
                leg = self._lattice_retry(leg, a, b, planner, time_s, stop_at_first, allow_partial,
                                          sampler, validity, checker, free_yaw=len(goals[i]) == 2,
                                          max_motions=max_motions)
                if leg.exact:
                    endpoints[i + 1] = leg.states[-1]  # a free goal yaw the grid reached
            legs.append(leg)
            if not leg.exact:
                break
        path = self._assemble(legs, len(endpoints) - 1, planner, checker, sampler,
                              settler.settles - settles0, allow_partial)
        if path.status != "exact":
            path.reason = _failure_reason(legs[-1], len(legs), len(goals), planner, time_s, max_motions,
                                          path.status)
        return path

    def settler_for(self, keep_outs: Sequence[Any] = ()) -> Settler:
        """This map's Settler with the keep-outs (``Settler.with_keep_outs``; the base one for
        none). The last one asked for is kept, so replans with the same keep-outs share it
        (and its patched stand layer and lattice graph).

        Raises:
            InvalidInput: a keep-out without finite x, y, top or a positive radius.
        """
        key = tuple(keep_outs)
        if not key:
            return self.settler
        if self._keep_out_settler is None or self._keep_out_settler.keep_outs != key:
            self._keep_out_settler = self.settler.with_keep_outs(key)
        return self._keep_out_settler

    def _lattice_retry(
        self, leg: LegOutcome, a: tuple[float, float, float], b: tuple[float, float, float],
        planner: str, time_s: float, stop_at_first: bool, allow_partial: bool,
        sampler: SurfaceSampler, validity: StateValidity, checker: MotionChecker,
        free_yaw: bool = False, max_motions: int | None = None,
    ) -> LegOutcome:
        """The leg solved again, seeded by a lattice path (``lattice_seed``), or the failed
        leg with the grid search's time added. Times count from the leg's first attempt.
        With ``free_yaw`` (a goal given without a yaw) the grid may reach the goal at another
        yaw; the retried leg then ends there."""
        t0 = time.perf_counter()
        chain = lattice_seed(validity, checker, a, b, self.bounds_xy, graphs=self.lattice_graphs,
                             free_goal_yaw=free_yaw)
        if chain is None or chain_cost(chain, checker) is None:
            leg.plan_time_s += time.perf_counter() - t0
            leg.lattice = "the 0.5 m lattice grid connects no path either"
            return leg
        spent = leg.plan_time_s + (time.perf_counter() - t0)
        b = chain[-1]
        retry = self._solve_leg(a, b, planner, time_s, stop_at_first, allow_partial,
                                sampler, validity, checker, chain, max_motions)
        if not retry.exact:
            leg.plan_time_s = spent + retry.plan_time_s
            leg.lattice = "a lattice path was found but did not check again"
            return leg
        retry.plan_time_s += spent
        retry.first_solution_s = None if retry.first_solution_s is None else retry.first_solution_s + spent
        retry.history = [(t + spent, c) for t, c in retry.history]
        return retry

    def _solve_leg(
        self, start: tuple[float, float, float], goal: tuple[float, float, float], planner: str,
        time_s: float, stop_at_first: bool, allow_partial: bool, sampler: SurfaceSampler,
        validity: StateValidity, checker: MotionChecker, warm_start: Any = None,
        max_motions: int | None = None,
    ) -> LegOutcome:
        seed = seed_states(warm_start, start, goal) if warm_start is not None else None
        seed_cost = chain_cost(seed, checker) if seed is not None else None

        problem = build_leg_problem(self.bounds_xy, start, goal, sampler, validity, checker)
        history: list[tuple[float, float]] = []
        t0 = time.perf_counter()

        sampler.clear_informed()
        motions0 = checker.motions_checked
        motions_first: list[int] = []
        if seed is not None and seed_cost is not None:  # the seed is the incumbent at t = 0
            history.append((0.0, seed_cost))
            motions_first.append(0)
            if self.informed_sampling:
                sampler.restrict_to_informed(start[:2], goal[:2], seed_cost)
            sampler.prepend(seed[1:-1])

        def on_solution(_planner: Any, _states: Any, cost: Any) -> None:
            c = float(cost.value())
            if history and c >= history[-1][1]:
                return  # not better than the incumbent (a warm start the planner does not know)
            history.append((time.perf_counter() - t0, c))
            if self.on_progress is not None:
                self.on_progress(self._leg, c)
            if not motions_first:
                motions_first.append(checker.motions_checked - motions0)
            if self.informed_sampling:
                sampler.restrict_to_informed(start[:2], goal[:2], c)

        callback = ob.ReportIntermediateSolutionFn(on_solution)
        problem.pdef.setIntermediateSolutionCallback(callback)
        ompl_planner = problem.make_planner(planner, self.planner_settings.get(planner))
        if allow_partial and hasattr(ompl_planner, "setConsiderApproximateSolutions"):
            ompl_planner.setConsiderApproximateSolutions(True)
        deadline = [0.0]

        budget = math.inf if max_motions is None else int(max_motions)
        sample_cap = None if max_motions is None else SAMPLES_PER_BUDGET_MOTION * int(max_motions)
        samples0 = sampler.states_sampled

        def should_stop() -> bool:
            return time.perf_counter() >= deadline[0] or (stop_at_first and bool(history)) or \
                checker.motions_checked - motions0 >= budget or \
                (sample_cap is not None and sampler.states_sampled - samples0 >= sample_cap)

        stop_fn = ob.PlannerTerminationConditionFn(should_stop)
        ptc = ob.PlannerTerminationCondition(stop_fn)
        t0 = time.perf_counter()
        deadline[0] = t0 + float(time_s)
        ompl_planner.solve(ptc)
        elapsed = time.perf_counter() - t0
        exact = bool(problem.pdef.hasExactSolution())
        states: list[tuple[float, float, float]] = []
        if problem.pdef.hasSolution():
            path = problem.pdef.getSolutionPath()
            states = [(s.getX(), s.getY(), s.getYaw()) for s in (path.getState(i) for i in range(path.getStateCount()))]
        if seed is not None and seed_cost is not None and (
                not exact or _states_cost(states, checker) >= seed_cost):
            states, exact = list(seed), True  # the planner found nothing cheaper than the seed
        if exact and not history:
            motions_first.append(checker.motions_checked - motions0)
            history.append((elapsed, _states_cost(states, checker)))
        first = history[0][0] if (exact and history) else None
        problem.pdef.clearSolutionPaths()
        return LegOutcome(states, exact, first, elapsed, history,
                          motions_first[0] if (exact and motions_first) else None,
                          checker.motions_checked - motions0, samples=sampler.states_sampled - samples0,
                          sample_cap=sample_cap)

    def _assemble(
        self, legs: list[LegOutcome], n_legs: int, planner: str, checker: MotionChecker,
        sampler: SurfaceSampler, settles: int, allow_partial: bool,
    ) -> PlannedPath:
        exact = len(legs) == n_legs and all(leg.exact for leg in legs)
        counters = {"states_sampled": sampler.states_sampled, "settles": settles}
        plan_time = float(sum(leg.plan_time_s for leg in legs))
        history: list[tuple[float, float]] = []
        t_off, c_off = 0.0, 0.0
        for leg in legs:
            history += [(t_off + t, c_off + c) for t, c in leg.history]
            t_off += leg.plan_time_s
            c_off += leg.history[-1][1] if leg.history else 0.0
        first = float(sum(leg.first_solution_s or 0.0 for leg in legs)) if exact else None
        if not exact and not (allow_partial and any(leg.states for leg in legs)):
            counters["motions_checked"] = checker.motions_checked
            return PlannedPath([], "failed", planner, float("inf"), 0.0, None, plan_time, counters, history)
        poses: list[PathPose] = []
        cost = 0.0
        unverified = 0
        for leg in legs:
            unverified += align_vertex_yaws(leg.states, checker)
        counters["turns_unverified"] = unverified
        if exact:
            counters["motions_to_first_solution"] = int(sum(leg.motions_to_first or 0 for leg in legs))
        states = [s for leg in legs for s in leg.states]
        for leg in legs:
            for a, b in zip(leg.states[:-1], leg.states[1:], strict=True):
                cost += self._append_motion(poses, checker, a, b)
        counters["motions_checked"] = checker.motions_checked
        if not poses and states:
            cost += self._append_motion(poses, checker, states[0], states[0])
        length = polyline_length_m(np.array([[p.pose.x, p.pose.y, p.pose.z] for p in poses]))
        status = "exact" if exact else "approximate"
        return PlannedPath(poses, status, planner, cost, length, first, plan_time, counters, history)

    def _append_motion(
        self, out: list[PathPose], checker: MotionChecker, a: tuple[float, float, float],
        b: tuple[float, float, float],
    ) -> float:
        """Append the motion's poses and return its cost.

        Kept: every turn-on-the-spot pose (at the checker's angular resolution), so the SE(3)
        path holds the turns the tracker drives and the planned wheel-contact track follows
        the arcs the wheels sweep; the straight part at ``waypoint_spacing_m``.
        """
        chk = checker.check_kept(a, b)
        kind = chk.poses.kind
        straight = np.flatnonzero(kind == 1)
        step = max(1, int(round(self.waypoint_spacing_m / checker.config.linear_resolution_m)))
        keep_straight = list(straight[::step])
        if straight.size and keep_straight[-1] != straight[-1]:
            keep_straight.append(int(straight[-1]))
        keep = [int(k) for k in np.flatnonzero(kind == 0)] + [int(k) for k in keep_straight] + \
            [int(k) for k in np.flatnonzero(kind == 2)]
        if not keep:
            keep = [0]
        if out:
            keep = keep[1:]  # the motion's first pose is the previous motion's last
        res = chk.result
        for k in keep:
            out.append(PathPose(
                pose=Pose.from_matrix(res.world_from_rover[k]),
                mode=MODE_BY_CODE[int(res.mode[k])],
                body_z_min_m=float(res.body_z_min_m[k]),
                body_z_max_m=float(res.body_z_max_m[k]),
                contacts_world=res.contacts_world[k],
            ))
        return chk.cost if chk.valid else float("inf")


def _failure_reason(leg: LegOutcome, index: int, n_goals: int, planner: str, time_s: float,
                    max_motions: int | None, status: str) -> str:
    """Why a plan is not exact: the leg that stopped short, its budget, what else was tried."""
    if max_motions is not None and leg.motions >= max_motions:
        budget = f"its budget of {max_motions} motion checks ({leg.plan_time_s:.1f} s)"
    elif leg.sample_cap is not None and leg.samples >= leg.sample_cap:
        budget = (f"its budget of {max_motions} motion checks: its search stopped growing after "
                  f"{leg.motions} motion checks and {leg.samples} sampled states (the cap, "
                  f"{SAMPLES_PER_BUDGET_MOTION} per budgeted motion; {leg.plan_time_s:.1f} s)")
    else:
        budget = f"its time limit of {time_s:g} s ({leg.motions} motion checks)"
    text = f"{planner} found no path to goal {index} of {n_goals} within {budget}"
    if leg.lattice:
        text += f"; {leg.lattice}"
    if status == "approximate":
        text += "; the path returned is the best partial one, it ends short of that goal"
    else:
        text += "; try a larger plan_time_s or another goal" + ("" if leg.lattice else ", or lattice_fallback")
    return text


def align_vertex_yaws(states: list[tuple[float, float, float]], checker: MotionChecker) -> int:
    """Give each intermediate vertex the heading of its outgoing segment, in place.

    The path tracker turns at a vertex straight from the incoming to the outgoing heading;
    with these yaws every motion's final turn is exactly that turn, so re-checking the
    motions validates what will be driven. A vertex whose direct turn does not check keeps
    its sampled yaw (its motions were validated through it); the count of those is returned.
    """
    kept = 0
    for i in range(1, len(states) - 1):
        x, y, yaw = states[i]
        nx, ny = states[i + 1][0], states[i + 1][1]
        if np.hypot(nx - x, ny - y) < 1e-9:
            continue
        heading = float(np.arctan2(ny - y, nx - x))
        cand = (x, y, heading)
        if checker.check_kept(states[i - 1], cand).valid and checker.check_kept(cand, states[i + 1]).valid:
            states[i] = cand
        else:
            kept += 1
    return kept


def _states_cost(states: list[tuple[float, float, float]], checker: MotionChecker) -> float:
    return float(sum(checker.evaluate(a, b)[1] for a, b in zip(states[:-1], states[1:], strict=True)))
