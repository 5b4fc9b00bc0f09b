"""Benchmark plans in worker processes: every task answers, in task order."""

from __future__ import annotations

from pathlib import Path

import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.planner.bench_pool import run_in_workers
from server.autonomy.planner.benchmark import Query, summarize
from server.autonomy.terrain_map import TerrainMap


def test_workers_plan_every_query_with_every_planner(mild_map: TerrainMap, tmp_path: Path) -> None:
    d = tmp_path / "mild"
    mild_map.save(d)
    queries = [Query("mild", (2.0, 5.0, 0.0), (5.0, 5.5, 0.0)), Query("mild", (5.0, 2.0, 1.57), (5.0, 5.0, 1.57))]
    rows = run_in_workers({"mild": d}, queries, ["rrtconnect", "abitstar"], time_s=0.5, seed=0, workers=2)
    assert [(r["planner"], r["query"]) for r in rows] == [
        ("rrtconnect", 0), ("rrtconnect", 1), ("abitstar", 0), ("abitstar", 1)]
    assert all(r["success"] and r["error"] == "" and r["motions_checked"] > 0 for r in rows)
    assert all(0 < r["motions_to_first_solution"] <= r["motions_checked"] for r in rows)
    summary = summarize(rows, ["rrtconnect", "abitstar"])
    assert summary["abitstar"]["success_rate"] == 1.0 and summary["abitstar"]["queries"] == 2
    assert summary["abitstar"]["median_first_solution_s"] <= 0.5


def test_bad_worker_arguments_are_rejected(tmp_path: Path) -> None:
    q = [Query("a", (1.0, 1.0, 0.0), (2.0, 2.0, 0.0))]
    with pytest.raises(InvalidInput, match="workers"):
        run_in_workers({"a": tmp_path}, q, ["abitstar"], 0.1, 0, workers=0)
    with pytest.raises(InvalidInput, match="map folder"):
        run_in_workers({}, q, ["abitstar"], 0.1, 0, workers=1)


def test_a_task_that_fails_in_its_worker_is_a_failed_row_and_the_rest_go_on(
        mild_map: TerrainMap, tmp_path: Path) -> None:
    d = tmp_path / "mild"
    mild_map.save(d)
    (tmp_path / "empty").mkdir()
    queries = [Query("empty", (2.0, 5.0, 0.0), (5.0, 5.5, 0.0)),
               Query("mild", (2.0, 5.0, 0.0), (5.0, 5.5, 0.0))]
    rows = run_in_workers({"mild": d, "empty": tmp_path / "empty"}, queries, ["rrtconnect"],
                          time_s=0.5, seed=0, workers=1)
    assert rows[0]["success"] is False and rows[0]["error"].startswith("MapBuildError: no map at")
    assert rows[1]["success"] is True and rows[1]["error"] == ""
