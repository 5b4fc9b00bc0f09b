"""``rover campaign``: bad specs exit 2 with a message; ``report`` rewrites a folder's report."""

from __future__ import annotations

import json

from server.campaign.pool_backend import PoolBackend
from server.campaign.runner import run_campaign
from server.campaign.spec import parse_spec
from server.cli.main import run
from tests.campaign import trial_fns


def test_bad_spec_and_bad_scale_exit_2_with_a_message(tmp_path, capsys) -> None:
    assert run(["campaign", "run", "table9", "--out", str(tmp_path)]) == 2
    assert "neither a file nor a built-in" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nsites: [{name: a, site_id: 7}]\ncells: [{site: a, trials: 1}]\n")
    assert run(["campaign", "run", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "sites.0.site_id" in capsys.readouterr().err
    assert run(["campaign", "run", "smoke", "--trials-scale", "-1", "--out", str(tmp_path)]) == 2
    assert "trials-scale" in capsys.readouterr().err
    assert run(["campaign", "report", str(tmp_path / "empty")]) == 2


def test_report_command_writes_the_tables(tmp_path, capsys) -> None:
    spec = parse_spec({"name": "c", "sites": [{"name": "a", "site_id": 1, "size_m": 10}],
                       "cells": [{"site": "a", "trials": 2}]})
    run_campaign(spec, tmp_path, trial_fns.random_walk_trial, PoolBackend(2), progress=False)
    assert run(["campaign", "report", str(tmp_path), "--no-figures"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["table1_missing"] == []
    assert "| a | Num. Trials | 2 (2) |" in (tmp_path / "report.md").read_text()
