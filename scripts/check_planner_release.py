"""Is the old Planner freed when the mission plan function's cache key changes?

    PYTHONPATH=. python scripts/check_planner_release.py

Plans three times on site 1's 12 m map with a keep-out that moves each time (a new cache
key, as after a recovery), keeps a weak reference to each Planner and prints which are
still alive after ``gc.collect()``. Backs the finding in docs/benchmarks.md (issue 20).
"""

from __future__ import annotations

import gc
import os
import weakref

from server.autonomy.recovery import KeepOut
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.mission.config import MissionConfig
from server.mission.plan_fn import make_plan_fn
from server.sim.site_map import load_or_build_site_map


def main() -> None:
    tmap = load_or_build_site_map(1, 0, 12.0)
    fn = make_plan_fn(DEFAULT_SPEC, MissionConfig(site_id=1, size_m=12.0, plan_time_s=0.5))
    cache = next(c.cell_contents for c in fn.__closure__ or ()
                 if isinstance(c.cell_contents, dict) and "planner" in c.cell_contents)
    refs: list[weakref.ref] = []
    for k in range(3):
        try:
            fn(tmap, (6.0, 6.0, 0.0), (9.0, 9.0), (KeepOut(3.0 + k, 3.0, 0.3, 5.0),))
        except Exception as exc:  # noqa: BLE001 (a diagnosis: report and go on)
            print("plan failed:", type(exc).__name__, str(exc)[:80])
        refs.append(weakref.ref(cache["planner"]))
        gc.collect()
        print(f"after plan {k}: alive", [r() is not None for r in refs], flush=True)


if __name__ == "__main__":
    main()
    os._exit(0)  # a process that planned (ompl) can crash at interpreter exit
