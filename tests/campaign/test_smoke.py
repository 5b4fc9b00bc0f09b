"""CI smoke run: the built-in ``smoke`` campaign with the real run_mission, through the CLI.

Three short missions on a 16 m benign site (truth localizer, 150 s sim limit): the report's
Table I must be complete, the trials must be real missions (distance, energy, seeds) and a
rerun must skip them all.
"""

from __future__ import annotations

import json
import math

from server.campaign.store import CampaignStore
from server.cli.main import run


def test_smoke_campaign_runs_real_missions_and_fills_table1(tmp_path, capsys) -> None:
    out_dir = tmp_path / "smoke"
    argv = ["campaign", "run", "smoke", "--workers", "2", "--no-progress", "--out", str(out_dir)]
    assert run(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert (summary["total"], summary["ran"], summary["errors"]) == (3, 3, 0), summary
    assert summary["table1_missing"] == []
    with CampaignStore(out_dir) as store:
        records = store.records()
    assert len(records) == 3
    for rec in records:
        r = rec.result or {}
        assert r["status"] in {"completed", "failed"}, r.get("message")
        assert r["config"]["seed"] == rec.trial.seed and r["config"]["site_id"] == 1
        assert r["distance_m"] > 0.5 and math.isfinite(r["energy_kj_per_m"])
        assert r["sim_s"] <= rec.trial.max_sim_s + 5.0
        assert len(r["figure"]["trace"]["truth_xyz"]) > 10
    # The 16 m benign site's goal is reachable: at least one of the three gets there (with
    # 90 s of sim time, as first written, all three timed out 1 m short).
    assert any((rec.result or {}).get("status") == "completed" for rec in records)
    # recovery on and off ran the same seeded site (paired trials)
    seeds = {(rec.trial.modes, rec.trial.recovery): rec.trial.seed for rec in records}
    assert seeds[(1, True)] == seeds[(1, False)] == seeds[(2, True)]
    md = (out_dir / "report.md").read_text()
    assert "## Table I, recovery ON" in md and "## Table I, recovery OFF" in md
    assert "| site1 | Num. Trials | 1 (2) | 1 (2) |" in md
    assert "| Disengagements OFF (/10 m) | Disengagements ON (/10 m) |" in md
    assert (out_dir / "fig4_sites.png").is_file()
    assert (out_dir / "fig5" / "site1" / "path.png").is_file()
    # resume: nothing left to run
    assert run(argv + ["--no-report"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert (again["ran"], again["skipped"]) == (0, 3)
