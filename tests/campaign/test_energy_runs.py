"""Issue 21 on campaign folders: reading energy traces, refusing evaluation seeds, comparing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput, ModeCostModelError
from server.autonomy.seeds import protocol_seed
from server.campaign.energy_runs import (
    compare,
    compare_markdown,
    learn_from_campaigns,
    runs_from_store,
)
from server.campaign.store import DB_NAME, CampaignStore
from server.campaign.trials import TrialConfig, TrialRecord

EVAL = protocol_seed("evaluation", "test energy", 0)
TUNE = protocol_seed("tuning", "test energy", 0)


def _trial(cell: str, seed: int, modes: int, mode_cost: str = "fixed") -> TrialConfig:
    return TrialConfig(trial_id=f"{cell}/{seed}", cell=cell, replicate=0, seed=seed,
                       site_name="site1", site_id=1, size_m=40.0, goals=None, goal_count="single",
                       modes=modes, map_kind="global", localizer="truth", recovery=True,
                       planner="abitstar", plan_time_s=5.0, max_sim_s=600.0, wall_timeout_s=900.0,
                       mode_cost=mode_cost)


def _result(distance: float, energy_j: float, status: str = "completed") -> dict:
    n = 20
    trace = {"t_s": list(np.arange(n) * 0.5), "truth_xyz": [[0.05 * k, 0.0, 0.7] for k in range(n)],
             "truth_yaw": [0.0] * n, "energy_j": list(np.linspace(0, energy_j, n)), "mode": [0] * n}
    return {"status": status, "distance_m": distance, "energy_j": energy_j,
            "energy_kj_per_m": energy_j / 1000.0 / distance, "figure": {"trace": trace},
            "provenance": {"commit": "abc"}}


def _store(folder: Path, rows: list[tuple[TrialConfig, dict | None]]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    with CampaignStore(folder / DB_NAME) as store:
        for t, res in rows:
            store.record(TrialRecord(t, "done" if res else "error", res, None if res else "died",
                                     "", 1.0, "pool"))
    return folder


def test_runs_are_read_with_their_seed_and_commit_and_eval_seeds_are_refused(tmp_path: Path) -> None:
    folder = _store(tmp_path / "c", [(_trial("a", EVAL, 2), _result(10.0, 5e4)),
                                     (_trial("b", TUNE, 2), None)])
    runs = runs_from_store(folder)
    assert len(runs) == 1 and runs[0][0].seed == EVAL and runs[0][0].commit == "abc"
    assert runs[0][1] == 40.0 and runs[0][0].energy_j[-1] == 5e4
    with pytest.raises(ModeCostModelError, match="evaluation seeds"):
        learn_from_campaigns([folder], "test")
    with pytest.raises(ModeCostModelError, match="no finished trial"):
        learn_from_campaigns([_store(tmp_path / "empty", [(_trial("b", TUNE, 2), None)])], "test")
    with pytest.raises(InvalidInput, match="campaign.sqlite"):
        runs_from_store(tmp_path / "nothing")


def test_compare_sums_energy_over_distance_and_pairs_seeds(tmp_path: Path) -> None:
    s2 = protocol_seed("evaluation", "test energy", 1)
    folder = _store(tmp_path / "c", [
        (_trial("one", EVAL, 1), _result(10.0, 60_000.0)),
        (_trial("one", s2, 1), _result(10.0, 40_000.0)),
        (_trial("fixed", EVAL, 2), _result(12.0, 48_000.0)),
        (_trial("fixed", s2, 2), None),  # an error: not completed, nothing driven
        (_trial("learned", EVAL, 2, "learned"), _result(10.0, 30_000.0, "failed")),
        (_trial("learned", s2, 2, "learned"), _result(10.0, 20_000.0)),
    ])
    table = compare(folder)
    cells = {c["config"]: c for c in table["cells"]}
    assert cells["one-mode"]["energy_kj_per_m"] == 5.0 and cells["one-mode"]["completed"] == 2
    assert cells["two-mode fixed"]["errors"] == 1 and cells["two-mode fixed"]["energy_kj_per_m"] == 4.0
    assert cells["two-mode learned"]["completed"] == 1
    assert cells["two-mode learned"]["energy_kj_per_m"] == 2.5
    paired = {p["config"]: p for p in table["paired"]}
    assert paired["two-mode fixed"]["seeds"] == 1
    assert paired["two-mode fixed"]["ratio_to_one_mode"] == pytest.approx(4.0 / 6.0, abs=1e-3)
    assert paired["two-mode learned"]["ratio_to_one_mode"] == 0.5
    md = compare_markdown(table)
    assert "| 1 | two-mode learned | 2 | 1 | 20.0 | 2.50 |" in md
