"""Recovery pairs: the same seed without and with recovery, and what counts as saved."""

from __future__ import annotations

import json
from typing import Any

from server.campaign.aggregate import trial_row
from server.campaign.recovery_pairs import pairs_markdown, pairs_summary, recovery_pairs
from server.campaign.spec import parse_spec
from server.campaign.spec_loader import load_spec
from server.campaign.trials import TrialRecord, expand_trials

SPEC = parse_spec({
    "name": "pairs", "seed": 3, "defaults": {"size_m": 12.0},
    "sites": [{"name": "s3", "site_id": 3}],
    "cells": [{"site": "s3", "modes": 1, "recovery": [True, False], "trials": 5},
              {"site": "s3", "modes": 2, "trials": 1}],  # recovery on only: no pair
})

# replicate -> (no-recovery outcome, recovery outcome): (status, failure kind)
OUTCOMES = {
    0: (("failed", "no_progress"), ("completed", None)),  # a snag, saved
    1: (("failed", "hub_snag"), ("failed", "hub_snag")),  # a snag, not saved
    2: (("failed", "collapse"), ("completed", None)),  # a collapse, saved
    3: (("completed", None), ("completed", None)),
    4: (("failed", "overheating"), ("failed", "overheating")),  # neither
}


def _result(status: str, kind: str | None) -> dict[str, Any]:
    return {"status": status, "distance_m": 7.5, "rot_distance_m": 1.0,
            "failures": int(status == "failed"), "recoveries": 1, "energy_kj_per_m": 4.0,
            "failure_class": kind, "events": [{"kind": kind}] if kind else []}


def _rows() -> list[Any]:
    rows = []
    for t in expand_trials(SPEC):
        off, on = OUTCOMES.get(t.replicate, (("completed", None), ("completed", None)))
        status, kind = on if t.recovery else off
        rows.append(trial_row(TrialRecord(t, "done", _result(status, kind), None, "", 1.0, "pool")))
    return rows


def test_pairs_join_the_same_seed_and_count_snags_saved() -> None:
    rows = _rows()
    pairs = recovery_pairs(rows)
    assert len(pairs) == 5  # the 2-mode cell has no recovery-off twin
    assert all(p.off.seed == p.on.seed and not p.off.recovery and p.on.recovery for p in pairs)
    assert {p.seed for p in pairs} == {r.seed for r in rows if not r.recovery}
    assert pairs_summary(pairs) == {"pairs": 5, "snag_ended_off": 2, "snag_saved_on": 1,
                                    "collapse_ended_off": 1, "collapse_saved_on": 1}
    md = pairs_markdown(pairs)
    assert "**1 of them completed** (50%)" in md
    assert md.count("(snag: saved)") == 1 and md.count("(snag)") == 1
    assert "no progress at 7.5 m (snag: saved) | completed, 7.5 m" in md


def test_an_errored_trial_makes_no_pair() -> None:
    rows = _rows()
    off0 = next(r for r in rows if not r.recovery and r.seed == rows[0].seed)
    t = next(t for t in expand_trials(SPEC) if t.trial_id == off0.trial_id)
    broken = trial_row(TrialRecord(t, "error", None, "boom", "", 1.0, "pool"))
    pairs = recovery_pairs([broken if r is off0 else r for r in rows])
    assert len(pairs) == 4 and rows[0].seed not in {p.seed for p in pairs}


def test_the_recovery_campaign_pairs_table1s_site3_trials() -> None:
    table1 = [t for t in expand_trials(load_spec("table1"))
              if t.site_name == "site3" and t.goal_count == "single" and t.recovery]
    rec = expand_trials(load_spec("recovery"))
    assert sorted(t.seed for t in rec if t.recovery) == sorted(t.seed for t in table1)
    assert sorted(t.seed for t in rec if not t.recovery) == sorted(t.seed for t in table1)
    assert {(t.localizer, t.leg_m) for t in rec} == {("truth", (6.0, 12.0))}
    json.dumps([t.to_dict() for t in rec])  # storable


def test_an_off_run_freed_from_a_snag_by_an_operator_counts_as_snag_ended() -> None:
    from server.campaign.recovery_pairs import RecoveryPair

    t_off, t_on = [t for t in expand_trials(SPEC) if t.replicate == 3 and t.modes == 1]
    freed = {**_result("completed", None), "failures": 1, "interventions": 1,
             "events": [{"kind": "hub_snag"}]}
    off = trial_row(TrialRecord(t_off if not t_off.recovery else t_on, "done", freed, None, "",
                                1.0, "pool"))
    on = trial_row(TrialRecord(t_on if t_on.recovery else t_off, "done",
                               _result("completed", None), None, "", 1.0, "pool"))
    pair = RecoveryPair("s3", "x", off.seed, off, on)
    assert off.event_kinds == ("hub_snag",) and pair.snag_ended and pair.saved
    overheated = trial_row(TrialRecord(off_t := (t_off if not t_off.recovery else t_on), "done",
                                       {**freed, "events": [{"kind": "overheating"}]}, None, "",
                                       1.0, "pool"))
    assert not RecoveryPair("s3", "x", off_t.seed, overheated, on).snag_ended
