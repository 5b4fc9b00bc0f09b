"""Plan in a child process, so a C++ crash in OMPL cannot take the caller down.

ompl 1.7.0's Python bindings can crash at interpreter exit after planning with
Python-defined samplers and objectives ("double free" / segfault in destructors). The
child therefore ends with ``os._exit`` once its answer is sent, and the parent treats a
child that died without answering as a ``PlanningFailed`` with the exit code.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from server.autonomy import errors
from server.autonomy.errors import PlanningFailed
from server.autonomy.path import PlannedPath
from server.autonomy.rover_spec import DEFAULT_SPEC, RoverSpec


def _child(conn: Any, map_source: Any, spec: RoverSpec, kwargs: dict[str, Any]) -> None:
    try:
        from server.autonomy.planner.planner import Planner
        from server.autonomy.terrain_map import TerrainMap

        tmap = TerrainMap.load(map_source) if isinstance(map_source, str | Path) else map_source
        path = Planner(tmap, spec).plan(**kwargs)
        conn.send(("ok", path.to_dict()))
    except errors.EuropaNavError as exc:
        conn.send(("error", type(exc).__name__, str(exc)))
    except Exception as exc:  # report anything else as a planning failure, with its type
        conn.send(("error", "PlanningFailed", f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()
        os._exit(0)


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
        ...), or PlanningFailed if the child crashed or timed out.
    """
    if timeout_s is None:
        timeout_s = float(plan_kwargs.get("time_s", 5.0)) * max(1, len(goals)) + 120.0
    ctx: Any = mp.get_context(start_method)
    parent, child = ctx.Pipe(duplex=False)
    kwargs = dict(plan_kwargs, start=tuple(start), goals=[tuple(g) for g in goals])
    src = str(map_source) if isinstance(map_source, str | Path) else map_source
    proc = ctx.Process(target=_child, args=(child, src, spec, kwargs), daemon=True)
    proc.start()
    child.close()
    try:
        if not parent.poll(timeout_s):
            proc.kill()
            raise PlanningFailed(f"planner worker gave no answer within {timeout_s:.0f} s; "
                                 "try a shorter time_s or a smaller map")
        try:
            msg = parent.recv()
        except EOFError:
            msg = None
    finally:
        proc.join(timeout=10.0)
        if proc.is_alive():
            proc.kill()
        parent.close()
    if msg is None:
        raise PlanningFailed(f"planner worker died (exit code {proc.exitcode}) before answering; "
                             "the map or OMPL crashed, see the worker's stderr")
    if msg[0] == "ok":
        return PlannedPath.from_dict(msg[1])
    exc_type = getattr(errors, msg[1], PlanningFailed)
    if not (isinstance(exc_type, type) and issubclass(exc_type, errors.EuropaNavError)):
        exc_type = PlanningFailed
    raise exc_type(msg[2])
