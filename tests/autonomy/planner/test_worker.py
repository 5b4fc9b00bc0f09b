"""Planning in a worker process returns the same kind of answer and the same errors."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from server.autonomy.errors import OutsideMap, PlanningFailed
from server.autonomy.planner import plan_in_subprocess
from server.autonomy.terrain_map import TerrainMap


def test_worker_plans_from_a_saved_map_and_reraises_typed_errors(mild_map: TerrainMap, tmp_path: Path) -> None:
    d = tmp_path / "map"
    mild_map.save(d)
    path = plan_in_subprocess(d, (2.0, 5.0, 0.0), [(5.0, 5.5)], planner="rrtconnect", time_s=1.0, seed=0)
    assert path.status == "exact" and len(path.poses) >= 2
    with pytest.raises(OutsideMap):
        plan_in_subprocess(d, (-5.0, 5.0, 0.0), [(5.0, 5.5)], time_s=0.5)


class _ExitOnUnpickle:
    """A map source whose unpickling ends the child at once, like a C++ crash in the map."""

    def __reduce__(self) -> object:
        return (os._exit, (3,))


def test_a_worker_that_dies_is_a_planning_failure_with_its_exit_code() -> None:
    with pytest.raises(PlanningFailed, match=r"exit code 3\)"):
        plan_in_subprocess(_ExitOnUnpickle(), (2.0, 5.0, 0.0), [(5.0, 5.5)], time_s=0.5)
