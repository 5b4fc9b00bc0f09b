"""Plan in a child process, so a C++ crash in OMPL cannot take the caller down.

ompl 1.7.0's Python bindings can crash at interpreter exit after planning with
Python-defined samplers and objectives ("double free" / segfault in destructors). The
child (a :class:`server.childproc.Child`) therefore ends with ``os._exit`` once its answer is
sent, and the parent treats a child that died without answering as a ``PlanningFailed`` with
the exit code.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from server.autonomy.errors import EuropaNavError, PlanningFailed
from server.autonomy.path import PlannedPath
from server.autonomy.planner.planner import Planner
from server.autonomy.rover_spec import DEFAULT_SPEC, RoverSpec
from server.autonomy.terrain_map import TerrainMap
from server.childproc import Channel, ChildCrashed, ChildFailed, ChildTimeout, run_in_child

SETUP_SLACK_S = 120.0
"""Seconds the worker may take beyond the planning time (start, map loading, settling)."""


def _plan_child(channel: Channel, map_source: Any, spec: RoverSpec,
                kwargs: dict[str, Any]) -> dict[str, Any]:
    tmap = TerrainMap.load(map_source) if isinstance(map_source, str | Path) else map_source
    return Planner(tmap, spec).plan(**kwargs).to_dict()


def plan_in_subprocess(
    map_source: Any,
    start: Sequence[float],
    goals: Sequence[Sequence[float]],
    spec: RoverSpec = DEFAULT_SPEC,
    timeout_s: float | None = None,
    start_method: str = "spawn",
    **plan_kwargs: Any,
) -> PlannedPath:
    """Run ``Planner(map, spec).plan(start, goals, **plan_kwargs)`` in a worker process.

    Args:
        map_source: A TerrainMap folder (str/Path, loaded in the child: cheapest) or a
            TerrainMap (pickled to the child).
        start, goals, plan_kwargs: As ``Planner.plan``.
        spec: Rover numbers.
        timeout_s: Give up (and kill the child) after this many seconds; default is the
            planning time per leg times the number of legs plus 120 s for set-up.
        start_method: "spawn" or "forkserver" (never fork: OMPL and threads do not mix).

    Raises:
        The engine error the child raised (OutsideMap, GoalNotTraversable, InvalidInput,
        ...), or PlanningFailed if the child crashed, timed out or raised anything else.
    """
    if timeout_s is None:
        timeout_s = float(plan_kwargs.get("time_s", 5.0)) * max(1, len(goals)) + SETUP_SLACK_S
    kwargs = dict(plan_kwargs, start=tuple(start), goals=[tuple(g) for g in goals])
    src = str(map_source) if isinstance(map_source, str | Path) else map_source
    try:
        payload = run_in_child(_plan_child, src, spec, kwargs, name="planner worker",
                               timeout_s=timeout_s, reraise=(EuropaNavError,),
                               start_method=start_method)
    except ChildTimeout as exc:
        raise PlanningFailed(f"planner worker gave no answer within {timeout_s:.0f} s; "
                             "try a shorter time_s or a smaller map") from exc
    except ChildCrashed as exc:
        raise PlanningFailed(f"{exc}: the map or OMPL crashed, see the worker's "
                             "stderr") from exc
    except ChildFailed as exc:  # anything else is a planning failure, with its type
        raise PlanningFailed(str(exc)) from exc
    return PlannedPath.from_dict(payload)
