"""The report: Table I numbers (ours beside the paper's), recovery side by side, failure classes."""

from __future__ import annotations

import csv
import math

import pytest

from server.autonomy.errors import InvalidInput
from server.campaign.aggregate import CellStats, site_average_rate, weighted_average_rate
from server.campaign.paper_table import PAPER_CELLS, failure_class
from server.campaign.pool_backend import PoolBackend
from server.campaign.report import write_report
from server.campaign.runner import run_campaign
from server.campaign.spec import parse_spec
from server.campaign.store import CampaignStore
from tests.campaign import trial_fns

SPEC = parse_spec(
    {
        "name": "rep",
        "seed": 5,
        "defaults": {"size_m": 12.0},
        "sites": [{"name": "s1", "site_id": 1}, {"name": "s3", "site_id": 3}],
        "cells": [
            {"site": "s1", "modes": 1, "trials": 2},
            {"site": "s1", "map": "local", "trials": 1},
            {"site": "s3", "modes": 1, "recovery": [True, False], "trials": 3},
            {"site": "s3", "goals": "multi", "modes": 2, "trials": 1},
        ],
    }
)


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep")
    run_campaign(SPEC, out, trial_fns.raising_trial, PoolBackend(2), progress=False)
    files = write_report(out)
    with CampaignStore(out) as store:
        records = store.records()
    return out, files, records


def _table(out) -> list[dict[str, str]]:
    with (out / "table1.csv").open() as f:
        return list(csv.DictReader(f))


def _entry(rows, recovery: str, site: str, column: str, metric: str) -> dict[str, str]:
    (hit,) = [r for r in rows if (r["recovery"], r["site"], r["column"], r["metric"])
              == (recovery, site, column, metric)]
    return hit


def test_table1_numbers_are_the_trials_sums_and_means(campaign) -> None:
    out, files, records = campaign
    ok = [r for r in records if r.state == "done" and r.trial.site_name == "s3"
          and r.trial.cell == "s3.global.single.m1.norec"]
    assert len(ok) == 2  # replicate 1 raised: it stays in the table as an error
    rows = _table(out)
    e = lambda m: _entry(rows, "False", "s3", "global single 1-mode", m)  # noqa: E731
    dist = sum(r.result["distance_m"] for r in ok)
    fails = sum(r.result["failures"] for r in ok) + 1  # the error counts as one failure
    assert float(e("trials")["ours"]) == 3
    assert float(e("errors")["ours"]) == 1
    assert float(e("completed")["ours"]) == sum(r.result["status"] == "completed" for r in ok)
    assert e("completed")["paper"] == "" and e("errors")["paper"] == ""
    assert float(e("distance_m")["ours"]) == pytest.approx(dist)
    assert float(e("rot_distance_m")["ours"]) == pytest.approx(sum(r.result["rot_distance_m"] for r in ok))
    assert float(e("failures")["ours"]) == fails
    assert float(e("rate_per_10m")["ours"]) == pytest.approx(10.0 * fails / dist)
    assert float(e("energy_kj_per_m")["ours"]) == pytest.approx(
        sum(r.result["energy_kj_per_m"] for r in ok) / 2)
    # the paper's value sits beside ours
    assert float(e("distance_m")["paper"]) == pytest.approx(131.4)
    assert float(_entry(rows, "True", "s1", "global single 1-mode", "energy_kj_per_m")["paper"]) == 23.3
    # a configuration the paper did not run has no paper value
    assert _entry(rows, "True", "s3", "global multi 2-mode", "trials")["paper"] == ""
    assert files.missing == []


def test_markdown_has_both_recovery_tables_side_by_side_rates_and_errors(campaign) -> None:
    out, files, records = campaign
    md = files.markdown.read_text()
    assert "## Table I, recovery ON" in md and "## Table I, recovery OFF" in md
    assert "| s1 | Dist. [m] |" in md and "(33.5)" in md and "(0.64)" in md
    assert "| Disengagements OFF (/10 m) | Disengagements ON (/10 m) | Raw failure events" in md
    assert "Recovery OFF ended each trial at its first failure" in md
    with (out / "recovery.csv").open() as f:
        rec = {(r["site"], r["configuration"]): r for r in csv.DictReader(f)}
    both = rec[("s3", "global single 1-mode")]
    # replicate 1 of each raised: it stays, as a trial, an error and a disengagement
    assert (both["trials_on"], both["trials_off"]) == ("3", "3")
    assert (both["errors_on"], both["errors_off"]) == ("1", "1")
    off = [r for r in records if r.trial.cell == "s3.global.single.m1.norec"]
    assert int(both["disengagements_off"]) == 1 + sum(
        r.result["failures"] for r in off if r.state == "done")
    assert int(both["raw_events_on"]) >= int(both["disengagements_on"]) >= 1
    assert math.isfinite(float(both["rate_on_per_10m"]))
    assert math.isfinite(float(both["rate_off_per_10m"]))
    # the paper's value beside ours: site 3 global single 1-mode, 7 failures over 131.4 m
    assert (both["paper_failures"], float(both["paper_rate_per_10m"])) == (
        "7", pytest.approx(10 * 7 / 131.4))
    assert "| 7 (0.53) |" in md
    site = rec[("s3", "all")]  # the site's total against the paper's site total
    assert site["paper_failures"] == "14" and int(site["trials_on"]) == 4
    total = rec[("all", "all")]
    assert total["paper_failures"] == "24" and int(total["errors_on"]) + int(
        total["errors_off"]) == sum(r.state == "error" for r in records)
    errors = [r for r in records if r.state == "error"]
    assert errors and all(f"- {r.trial.trial_id}: RuntimeError" in md for r in errors)
    assert (out / "fig4_sites.png").stat().st_size > 10_000


def test_report_json_names_its_commit_seeds_and_headline(campaign) -> None:
    import json

    from server.campaign.provenance import code_commit

    out, _, records = campaign
    rep = json.loads((out / "report.json").read_text())
    assert rep["seeds_kind"] == "evaluation"
    assert rep["provenance"]["commits"] == [code_commit()[0]]
    assert sum(rep["provenance"]["trials_per_commit"].values()) == len(records)
    h = rep["headline"]
    assert h["trials"] == len(records) and h["errors"] == sum(r.state == "error" for r in records)
    assert h["completed_off"].endswith(f"of {sum(not r.trial.recovery for r in records)}")
    assert h["paper_failures_per_10m"] == pytest.approx(10 * 24 / 435.3, abs=1e-3)


def test_failures_are_broken_down_by_the_paper_classes(campaign) -> None:
    out, _, records = campaign
    with (out / "failures.csv").open() as f:
        frows = list(csv.DictReader(f))
    failed_off = sum(r.result["failures"] for r in records
                     if r.state == "done" and not r.trial.recovery)
    (snag,) = [r for r in frows if (r["recovery"], r["site"], r["class"]) == ("False", "all", "hub snag")]
    assert int(snag["disengagements"]) == failed_off
    assert snag["paper_all_sites"] == "12"
    assert {r["class"] for r in frows} == {"hub snag", "overhang/vertical", "collapse",
                                           "overheating", "other", "error"}
    (err,) = [r for r in frows if (r["recovery"], r["site"], r["class"]) == ("False", "all", "error")]
    assert int(err["disengagements"]) == sum(r.state == "error" for r in records
                                             if not r.trial.recovery) > 0


def test_failure_kinds_map_to_the_paper_classes() -> None:
    assert failure_class("hub_snag") == "hub snag"
    assert failure_class("overhang_stuck") == "overhang/vertical"
    assert failure_class("collapse") == "collapse"
    assert failure_class("overheating") == "overheating"
    for other in ("tip_over", "limb_saturation", "no_progress", None):
        assert failure_class(other) == "other"


def test_the_paper_averaging_conventions_reproduce_its_printed_averages() -> None:
    def cells(site: int) -> list[CellStats]:
        return [CellStats(trials=p.trials, distance_m=p.distance_m or 0.0, failures=p.failures or 0)
                for (s, _), p in PAPER_CELLS.items() if s == site]

    assert site_average_rate(cells(2)) == pytest.approx(0.93, abs=0.01)
    assert site_average_rate(cells(3)) == pytest.approx(0.59, abs=0.01)
    assert weighted_average_rate(cells(1) + cells(2) + cells(3)) == pytest.approx(0.64, abs=0.01)


def test_report_of_an_empty_folder_says_what_to_do(tmp_path) -> None:
    with pytest.raises(InvalidInput, match="rover campaign run"):
        write_report(tmp_path)


def test_a_cell_that_never_drove_has_no_rate_or_energy() -> None:
    from server.campaign.aggregate import MIN_DISTANCE_M, cell_stats

    rows = [r for r in _rows_with_distance(0.0002)]
    s = cell_stats(rows)
    assert s.trials == 1 and s.failures == 1
    assert math.isnan(s.rate_per_10m) and math.isnan(s.energy_kj_per_m)
    s = cell_stats(list(_rows_with_distance(MIN_DISTANCE_M * 4)))
    assert s.rate_per_10m == pytest.approx(10.0 / (MIN_DISTANCE_M * 4))


def _rows_with_distance(d: float):
    from server.campaign.aggregate import trial_row
    from server.campaign.trials import TrialRecord, expand_trials

    t = expand_trials(SPEC)[0]
    result = {"status": "failed", "distance_m": d, "rot_distance_m": 0.0, "failures": 1,
              "energy_kj_per_m": 5.0 / max(d, 1e-9), "failure_class": "hub_snag", "events": []}
    yield trial_row(TrialRecord(t, "done", result, None, "", 1.0, "pool"))


def test_the_trials_table_shows_no_energy_per_metre_for_a_trial_that_never_drove() -> None:
    from server.campaign.report import _trials_markdown

    still = _trials_markdown(list(_rows_with_distance(0.0002))).splitlines()[-1].split("|")
    moved = _trials_markdown(list(_rows_with_distance(2.0))).splitlines()[-1].split("|")
    assert still[9].strip() == "-"  # not 25,000 kJ/m
    assert moved[9].strip() == "2.5"


def test_a_wall_clock_timeout_stays_in_the_table_as_an_error_and_a_failure() -> None:
    from server.campaign.aggregate import cell_stats, trial_row
    from server.campaign.trials import TrialRecord, expand_trials

    t = expand_trials(SPEC)[0]
    done = next(_rows_with_distance(4.0))
    timed_out = trial_row(TrialRecord(t, "error", None, "trial passed its wall-clock limit "
                                      "of 900 s: killed", "", 900.0, "pool"))
    s = cell_stats([done, timed_out])
    assert (s.trials, s.errors, s.completed) == (2, 1, 0)
    assert s.failures == 2 and s.raw_events == 1  # the timeout is one of each
    assert s.distance_m == pytest.approx(4.0)
    assert s.rate_per_10m == pytest.approx(10.0 * 2 / 4.0)
    assert s.failure_classes["error"] == 1 and s.failure_classes["hub snag"] == 1


def test_goal_redraws_are_counted_in_the_report() -> None:
    from server.campaign.aggregate import trial_row
    from server.campaign.report import _redraws_line, _trials_markdown, redraw_counts
    from server.campaign.trials import TrialRecord, expand_trials

    t = expand_trials(SPEC)[0]
    base = {"status": "completed", "distance_m": 9.0, "rot_distance_m": 1.0, "failures": 0,
            "energy_kj_per_m": 20.0, "events": []}
    rows = [trial_row(TrialRecord(t, "done", {**base, "goal_redraws": n}, None, "", 1.0, "pool"))
            for n in (0, 2, 1)]
    fixed = trial_row(TrialRecord(t, "done", base, None, "", 1.0, "pool"))
    assert redraw_counts([*rows, fixed]) == {"trials_drawn": 3, "redraws": 3, "trials_redrawn": 2}
    assert "**3 drawn goal sets were rejected and redrawn** (2 trials" in _redraws_line(rows)
    assert "no trial recorded a checked goal draw" in _redraws_line([fixed])
    table = _trials_markdown([rows[1], fixed]).splitlines()
    assert table[2].split("|")[12].strip() == "2" and table[3].split("|")[12].strip() == "-"


def test_the_trials_table_shows_the_traverse_rmse_and_the_truth_at_the_goal() -> None:
    from server.campaign.aggregate import cell_stats, trial_row
    from server.campaign.report import _trials_markdown
    from server.campaign.trials import TrialRecord, expand_trials

    t = expand_trials(SPEC)[0]
    result = {"status": "completed", "distance_m": 9.0, "rot_distance_m": 1.0, "failures": 0,
              "energy_kj_per_m": 20.0, "events": [], "rmse_wheel_contact_m": 0.04,
              "rmse_wheel_contact_traverse_m": 0.11, "goal_error_truth_m": 0.21,
              "estimate_error_at_goal_m": 0.07}
    row = trial_row(TrialRecord(t, "done", result, None, "", 1.0, "pool"))
    cells = _trials_markdown([row]).splitlines()[2].split("|")
    assert [c.strip() for c in cells[10:11] + cells[13:16]] == ["0.040", "0.110", "0.21", "0.07"]
    s = cell_stats([row])
    assert s.rmse_traverse_m == pytest.approx(0.11) and s.rmse_wheel_contact_m == pytest.approx(0.04)


def test_failures_cleared_by_interventions_count_by_their_class() -> None:
    from server.campaign.aggregate import cell_stats, trial_row
    from server.campaign.trials import TrialRecord, expand_trials

    t = expand_trials(SPEC)[0]
    snag = {"kind": "hub_snag"}
    done = {"status": "completed", "distance_m": 9.6, "rot_distance_m": 4.0, "failures": 2,
            "energy_kj_per_m": 11.0, "failure_class": None, "events": [snag, snag],
            "interventions": 2, "intervention_events": [snag, snag]}
    ended = {**done, "status": "failed", "failures": 2, "failure_class": "collapse",
             "events": [snag, {"kind": "collapse"}], "interventions": 1,
             "intervention_events": [snag]}
    rows = [trial_row(TrialRecord(t, "done", r, None, "", 1.0, "pool")) for r in (done, ended)]
    assert rows[0].failure_class == "" and rows[1].failure_class == "collapse"
    s = cell_stats(rows)
    assert s.failures == 4 and s.failure_classes["hub snag"] == 3
    assert s.failure_classes["collapse"] == 1 and s.failure_classes["other"] == 0


def test_classes_count_what_an_observer_saw_the_wheel_caught_on() -> None:
    """The monitor called a face a hub snag (kind), the simulator's truth did not
    (kind_truth, failure_class_truth; server.mission.failure_truth): tables count the truth."""
    from server.campaign.aggregate import cell_stats, trial_row
    from server.campaign.trials import TrialRecord, expand_trials

    t = expand_trials(SPEC)[0]
    face = {"kind": "hub_snag", "kind_truth": "overhang_stuck"}
    result = {"status": "failed", "distance_m": 6.0, "rot_distance_m": 1.0, "failures": 1,
              "energy_kj_per_m": 11.0, "failure_class": "hub_snag",
              "failure_class_truth": "overhang_stuck",
              "events": [face, {"kind": "hub_snag", "kind_truth": "hub_snag"}]}
    row = trial_row(TrialRecord(t, "done", result, None, "", 1.0, "pool"))
    assert row.failure_class == "overhang/vertical"
    assert row.raw_event_classes == ("overhang/vertical", "hub snag")
    s = cell_stats([row])
    assert s.failure_classes["overhang/vertical"] == 1 and s.failure_classes["hub snag"] == 0


def test_recovery_off_cells_give_raw_hub_snags_per_10m_and_planning_success(campaign) -> None:
    out, files, records = campaign
    with (out / "off_cells.csv").open() as f:
        cells = list(csv.DictReader(f))
    (cell,) = [c for c in cells if (c["site"], c["configuration"]) == ("s3", "global single 1-mode")]
    off = [r for r in records if r.trial.site_name == "s3" and not r.trial.recovery]
    ran = [r for r in off if r.state == "done"]
    snags = sum(e["kind"] == "hub_snag" for r in ran for e in r.result["events"])
    dist = sum(r.result["distance_m"] for r in ran)
    assert (int(cell["trials"]), int(cell["errors"])) == (len(off), len(off) - len(ran))
    assert int(cell["hub_snag_events"]) == snags
    assert float(cell["hub_snags_per_10m"]) == pytest.approx(10.0 * snags / dist, abs=1e-4)
    assert float(cell["planning_success"]) == 1.0  # no trial ended with a planning failure
    assert [c["site"] for c in cells] == ["s3", "s3", "all"]  # only s3 ran with recovery OFF
    assert "## Recovery OFF per cell: raw hub snags and planning success" in files.markdown.read_text()
