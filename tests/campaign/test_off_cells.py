"""Recovery OFF per cell: raw hub snags per 10 m and planning success (issue 21's comparison)."""

from __future__ import annotations

import math

import pytest

from server.campaign.aggregate import TrialRow
from server.campaign.off_cells import off_cell, off_cell_rows, off_cells_markdown


def _row(i: int, site: str = "site1", modes: int = 1, recovery: bool = False, dist: float = 10.0,
         events: tuple[str, ...] = (), failure_kind: str = "", state: str = "done") -> TrialRow:
    return TrialRow(trial_id=f"t{i}", cell=f"{site}.m{modes}", site_name=site, site_id=1, map_kind="global",
                    goal_count="single", modes=modes, recovery=recovery, seed=2**31 + i, state=state,
                    status="failed" if failure_kind else ("error" if state != "done" else "completed"),
                    distance_m=dist, rot_distance_m=0.0, failures=int(bool(failure_kind)), recoveries=0,
                    raw_events=len(events), energy_kj_per_m=20.0, rmse_wheel_contact_m=0.01,
                    failure_class="", raw_event_classes=events, wall_s=1.0, sim_s=10.0, error="",
                    failure_kind=failure_kind)


def test_one_cell_counts_raw_hub_snags_per_10m_and_planning_success() -> None:
    rows = [_row(0, events=("hub snag", "hub snag")), _row(1, dist=5.0, events=("collapse", "hub snag")),
            _row(2, dist=5.0, failure_kind="planning"), _row(3, state="error", dist=math.nan)]
    c = off_cell(rows)
    assert (c["trials"], c["errors"], c["distance_m"]) == (4, 1, 20.0)
    assert c["hub_snag_events"] == 3  # the collapse is not a hub snag
    assert c["hub_snags_per_10m"] == pytest.approx(1.5)
    assert c["planning_failures"] == 1
    assert c["planning_success"] == pytest.approx(2 / 3, abs=1e-4)  # over the 3 trials that ran


def test_rows_per_cell_site_and_campaign_keep_only_recovery_off() -> None:
    rows = [_row(0, modes=1, events=("hub snag",)), _row(1, modes=2, failure_kind="planning"),
            _row(2, site="site2", modes=1, dist=4.0, events=("hub snag", "hub snag")),
            _row(3, recovery=True, events=("hub snag",) * 5)]
    cells = off_cell_rows(rows)
    keys = [(c["site"], c["configuration"]) for c in cells]
    assert keys == [("site1", "global single 1-mode"), ("site1", "global single 2-mode"), ("site1", "all"),
                    ("site2", "global single 1-mode"), ("site2", "all"), ("all", "all")]
    total = cells[-1]
    assert total["hub_snag_events"] == 3 and total["distance_m"] == 24.0  # the ON trial is left out
    assert total["planning_success"] == pytest.approx(2 / 3, abs=1e-4)
    assert cells[1]["planning_success"] == 0.0
    md = off_cells_markdown(cells)
    assert "| site2 | global single 1-mode | 1 (0) | 4.0 | 2 | 5.000 | 0 | 100.0 % |" in md
    assert off_cell_rows([_row(9, recovery=True)]) == []
    assert off_cells_markdown([]) == "No trial ran with recovery OFF."
