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


def test_quality_ratios_and_paired_motion_counts() -> None:
    from server.autonomy.planner.benchmark import quality_and_pairs

    def row(planner: str, q: int, ok: bool, c1: float | None, c10: float | None, first: int | None) -> dict:
        return {"planner": planner, "map": "site2", "query": q, "success": ok, "cost_1s": c1,
                "cost_10s": c10, "motions_to_first_solution": first}

    rows = [row("abitstar", 0, True, 11.0, 10.0, 100), row("bitstar", 0, True, 12.0, 10.5, 300),
            row("abitstar", 1, True, None, 20.0, 900), row("bitstar", 1, True, 22.0, 21.0, 400),
            row("abitstar", 2, False, None, None, None), row("bitstar", 2, True, 30.0, 30.0, 50),
            row("abitstar", 3, False, None, None, None), row("bitstar", 3, False, None, None, None)]
    out = quality_and_pairs(rows, ["abitstar", "bitstar"])
    ratios = out["cost_1s_ratio_to_best"]
    assert ratios["abitstar"]["queries"] == 3  # query 3: nobody solved it
    assert ratios["abitstar"]["median_cost_1s_ratio_to_best"] is None  # 1.1, inf, inf
    assert ratios["bitstar"]["median_cost_1s_ratio_to_best"] == pytest.approx(22.0 / 20.0)
    pairs = out["paired_motions_to_first"]
    assert pairs["queries_both_solved"] == 2
    assert (pairs["median_abitstar"], pairs["median_bitstar"]) == (500.0, 350.0)
    assert (pairs["abitstar_fewer"], pairs["bitstar_fewer"]) == (1, 1)
