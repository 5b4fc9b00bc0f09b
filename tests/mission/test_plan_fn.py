"""The mission's plan function: replans keep one Planner, one map and one keep-out settler."""

from __future__ import annotations

import gc

from server.autonomy.planner import Planner
from server.autonomy.recovery import KeepOut
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.settle import Settler
from server.autonomy.terrain_map import TerrainMap
from server.mission.config import MissionConfig
from server.mission.plan_fn import make_plan_fn
from tests.autonomy.planner.maps import RES, bumpy_heights


def _live(cls: type) -> int:
    gc.collect()
    return sum(1 for o in gc.get_objects() if isinstance(o, cls))


def test_replans_with_moving_keep_outs_keep_one_planner_map_and_settler() -> None:
    # After a recovery the navigator re-shrinks the keep-outs before every plan, so each plan
    # has new keep-outs. What the old ones needed must go: each leg's OMPL problem used to
    # stay alive through OMPL's C++-held callbacks, with its settler (and before keep-outs
    # were a local patch, a whole map copy: ~170 MB a replan on a 40 m site).
    tmap = TerrainMap.from_heightfield(bumpy_heights(6.0, seed=5, count=4, smooth=True), RES)
    fn = make_plan_fn(DEFAULT_SPEC, MissionConfig(site_id=1, size_m=6.0, plan_time_s=0.3))
    maps0, planners0, settlers0 = _live(TerrainMap), _live(Planner), _live(Settler)
    for k in range(3):
        path = fn(tmap, (1.0, 1.0, 0.0), (5.0, 1.5), (KeepOut(3.0, 4.0 + 0.2 * k, 0.3, 5.0),))
        assert path.poses, "the plan must succeed to exercise the solved problem's release"
        assert _live(Planner) - planners0 == 1
        assert _live(TerrainMap) - maps0 == 0  # no map copies
        assert _live(Settler) - settlers0 == 2  # the map's and the current keep-outs'
