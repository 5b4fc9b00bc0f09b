"""The campaign runner: resume, crash isolation, timeouts and determinism (local pool)."""

from __future__ import annotations

import io

import pytest

from server.autonomy.errors import CampaignStoreMismatch, InvalidInput
from server.campaign.pool_backend import PoolBackend
from server.campaign.runner import run_campaign
from server.campaign.spec import CampaignSpec, parse_spec
from server.campaign.store import CampaignStore
from tests.campaign import trial_fns


def _spec(trials: int = 2, seed: int = 3, one_cell: bool = False) -> CampaignSpec:
    cells: list[dict[str, object]] = [{"site": "a", "modes": 1, "trials": trials}]
    if not one_cell:
        cells.append({"site": "b", "map": "local", "recovery": [True, False], "trials": trials})
    return parse_spec(
        {
            "name": "unit",
            "seed": seed,
            "defaults": {"size_m": 12.0, "wall_timeout_s": 60.0},
            "sites": [{"name": "a", "site_id": 1}, {"name": "b", "site_id": 3}],
            "cells": cells,
        }
    )


def _results(out) -> dict[str, dict]:
    with CampaignStore(out) as store:
        return {r.trial.trial_id: r.result for r in store.records() if r.result is not None}


def _strip(result: dict) -> dict:
    return {k: v for k, v in result.items() if k != "pid"}


def test_runs_every_trial_in_its_own_process_and_resumes(tmp_path) -> None:
    spec = _spec(trials=1)
    err = io.StringIO()
    first = run_campaign(spec, tmp_path, trial_fns.random_walk_trial, PoolBackend(2), stream=err)
    assert (first.total, first.ran, first.skipped, first.errors) == (3, 3, 0, 0)
    assert "3/3" in err.getvalue() and "ETA" in err.getvalue()
    results = _results(tmp_path)
    assert len(results) == 3
    assert len({r["pid"] for r in results.values()}) == 3  # a fresh process per trial
    assert {r["omp_threads"] for r in results.values()} == {"1"}  # no oversubscription
    again = run_campaign(spec, tmp_path, trial_fns.random_walk_trial, PoolBackend(2), progress=False)
    assert (again.ran, again.skipped) == (0, 3)
    # more trials per cell: only the new ones run, the old ones keep their results
    bigger = run_campaign(
        spec.scaled(2.0), tmp_path, trial_fns.random_walk_trial, PoolBackend(2), progress=False
    )
    assert (bigger.total, bigger.ran, bigger.skipped) == (6, 3, 3)
    assert all(_results(tmp_path)[k] == v for k, v in results.items())


def test_same_seeds_give_the_same_results_whatever_the_worker_count(tmp_path) -> None:
    spec = _spec(trials=1)
    run_campaign(spec, tmp_path / "one", trial_fns.random_walk_trial, PoolBackend(1), progress=False)
    run_campaign(spec, tmp_path / "two", trial_fns.random_walk_trial,
                 PoolBackend(2, start_method="forkserver"), progress=False)
    one, two = _results(tmp_path / "one"), _results(tmp_path / "two")
    assert set(one) == set(two)
    assert all(_strip(one[k]) == _strip(two[k]) for k in one)
    # a different campaign seed changes the draws
    run_campaign(
        _spec(trials=1, seed=4), tmp_path / "other", trial_fns.random_walk_trial, PoolBackend(2),
        progress=False,
    )
    other = _results(tmp_path / "other")
    assert all(other[k]["distance_m"] != one[k]["distance_m"] for k in one)


def test_exceptions_and_dead_workers_are_recorded_and_the_campaign_goes_on(tmp_path) -> None:
    spec = _spec(trials=2, one_cell=True)
    s = run_campaign(spec, tmp_path / "raise", trial_fns.raising_trial, PoolBackend(2),
                     progress=False)
    assert (s.ran, s.errors) == (2, 1)
    (err,) = [r for r in s.records if r.state == "error"]
    assert err.trial.replicate == 1 and "planner exploded" in (err.error or "")

    s = run_campaign(spec, tmp_path / "segv", trial_fns.segfault_trial, PoolBackend(2),
                     progress=False)
    assert (s.ran, s.errors) == (2, 1)
    (err,) = [r for r in s.records if r.state == "error"]
    assert "signal 11" in (err.error or "") and "about to crash" in err.log_tail

    # a rerun skips errors unless asked; with retry_errors only the errored trial reruns
    assert run_campaign(spec, tmp_path / "segv", trial_fns.random_walk_trial, progress=False).ran == 0
    s = run_campaign(spec, tmp_path / "segv", trial_fns.random_walk_trial, PoolBackend(2),
                     retry_errors=True, progress=False)
    assert (s.ran, s.errors) == (1, 0)
    assert len(_results(tmp_path / "segv")) == 2


def test_a_hanging_trial_is_killed_at_its_wall_limit(tmp_path) -> None:
    spec = parse_spec(
        {
            "name": "hang",
            "sites": [{"name": "hang", "site_id": 1}, {"name": "ok", "site_id": 1}],
            "cells": [
                {"site": "hang", "trials": 1, "wall_timeout_s": 4.0},
                {"site": "ok", "trials": 1, "wall_timeout_s": 300.0},
            ],
        }
    )
    s = run_campaign(spec, tmp_path, trial_fns.hanging_trial, PoolBackend(2), progress=False)
    by_site = {r.trial.site_name: r for r in s.records}
    assert (s.ran, s.errors) == (2, 1)
    assert "timed out" in (by_site["hang"].error or "")
    assert 3.9 < by_site["hang"].wall_s < 30.0
    assert by_site["ok"].state == "done"


def test_a_result_that_is_not_a_dict_is_an_error(tmp_path) -> None:
    s = run_campaign(_spec(trials=1, one_cell=True), tmp_path, trial_fns.not_a_dict_trial,
                     PoolBackend(2), progress=False)
    assert s.errors == 1
    assert "not a dict" in (s.records[0].error or "")


def test_a_folder_of_another_campaign_is_refused(tmp_path) -> None:
    run_campaign(_spec(trials=1, one_cell=True), tmp_path, trial_fns.random_walk_trial,
                 PoolBackend(2), progress=False)
    with pytest.raises(CampaignStoreMismatch, match="different configuration"):
        run_campaign(_spec(trials=1, seed=99, one_cell=True), tmp_path, trial_fns.random_walk_trial,
                     progress=False)


def test_bad_backend_arguments() -> None:
    with pytest.raises(InvalidInput, match="workers"):
        PoolBackend(0)
    with pytest.raises(InvalidInput, match="start method"):
        PoolBackend(1, start_method="fork")


def test_long_trials_are_started_first_and_every_trial_is_kept() -> None:
    from server.campaign.builtin import table1_spec
    from server.campaign.runner import expected_cost, longest_first
    from server.campaign.trials import expand_trials

    trials = expand_trials(table1_spec())
    order = longest_first(trials)
    assert sorted(t.trial_id for t in order) == sorted(t.trial_id for t in trials)
    costs = [expected_cost(t) for t in order]
    assert costs == sorted(costs, reverse=True)
    assert order[0].goal_count == "multi" and order[-1].site_id == 1
    # Ties keep the spec order (stable), so a rerun schedules the same way.
    multi = [t.trial_id for t in order if t.goal_count == "multi"]
    assert multi == [t.trial_id for t in trials if t.goal_count == "multi"]
