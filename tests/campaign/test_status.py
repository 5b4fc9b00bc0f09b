"""The status page: stored results with their commits, stale ones marked."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.seeds import protocol_seed
from server.campaign.provenance import code_commit
from server.campaign.status import read_entry, result_files, write_status

HEAD = "a" * 40
OLD = "b" * 40


def _result(path: Path, commit: str | None, **body: object) -> Path:
    d = dict(body)
    if commit is not None:
        d["provenance"] = {"commit": commit, "dirty": False, "date_utc": "2026-12-16T20:00:00Z",
                           "machine": "box", "cpus": 2, "load_1_5_15": [1.5, 1.0, 1.0],
                           "command": "rover bench mission --site 1"}
    path.write_text(json.dumps(d))
    return path


def test_results_at_another_commit_or_without_provenance_are_stale(tmp_path) -> None:
    _result(tmp_path / "loop.json", HEAD, bench="mission", realtime_factor_median=3.1,
            runs=[{"big": 1}], seeds_kind="tuning")
    _result(tmp_path / "old.json", OLD, bench="mission-recovery", fraction_saved=0.75)
    _result(tmp_path / "ancient.json", None, bench="planner", success_rate=0.95)
    camp = tmp_path / "t1"
    camp.mkdir()
    _result(camp / "report.json", None, campaign="table1", seeds_kind="evaluation",
            headline={"trials": 76, "disengagements_per_10m_off": 1.2})
    rep = json.loads((camp / "report.json").read_text())
    rep["provenance"] = {"commits": [HEAD, OLD], "date_utc": "2026-12-16T21:00:00Z"}
    (camp / "report.json").write_text(json.dumps(rep))

    out, entries = write_status([tmp_path, camp / "report.json"], tmp_path / "s" / "status.md",
                                head=HEAD)
    by = {e.name: e for e in entries}
    assert set(by) == {"loop", "old", "ancient", "t1"}
    assert not by["loop"].stale(HEAD)
    assert by["old"].stale(HEAD) and by["ancient"].stale(HEAD)
    assert by["t1"].stale(HEAD)  # one of its commits is not HEAD: mixed code versions
    assert by["loop"].headline == {"realtime_factor_median": 3.1}  # scalars only
    assert by["t1"].headline == {"trials": 76, "disengagements_per_10m_off": 1.2}
    md = out.read_text()
    assert "4 results, 1 produced at this commit, 3 stale" in md
    assert "| current |" in md
    assert f"**stale** (at {OLD[:10]})" in md
    assert "**stale** (no provenance: commit unknown)" in md
    assert f"**stale** (at {HEAD[:10]}, {OLD[:10]})" in md
    assert "| evaluation |" in md and "| tuning |" in md and "| unknown |" in md
    assert "- loop: `rover bench mission --site 1` (box, 2 CPUs, load 1.5)" in md
    assert not (tmp_path / "s" / "status.md.tmp").exists()


def test_bad_result_paths_and_files_are_refused(tmp_path) -> None:
    with pytest.raises(InvalidInput, match="neither a result file nor a folder"):
        result_files([tmp_path / "nope"])
    with pytest.raises(InvalidInput, match="no JSON results found"):
        write_status([tmp_path], tmp_path / "status.md", head=HEAD)
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(InvalidInput, match="is not JSON"):
        read_entry(tmp_path / "bad.json")
    (tmp_path / "bad.json").write_text("[1, 2]")
    with pytest.raises(InvalidInput, match="holds a JSON list"):
        read_entry(tmp_path / "bad.json")
    assert not (tmp_path / "status.md").exists()  # nothing half-written


def test_the_cli_writes_the_page_against_the_current_commit(tmp_path, capsys) -> None:
    from server.cli.main import run

    head = code_commit()[0]
    _result(tmp_path / "now.json", head, bench="mission", x=1,
            seeds_kind="evaluation")
    _result(tmp_path / "then.json", OLD, bench="mission", x=2)
    out = tmp_path / "status.md"
    assert run(["report", "status", str(tmp_path), "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["commit"] == head and summary["results"] == 2
    assert summary["stale"] == [str(tmp_path / "then.json")]
    assert summary["current"] == [str(tmp_path / "now.json")]
    assert "1 produced at this commit, 1 stale" in out.read_text()
    assert run(["report", "status", str(tmp_path / "missing"), "--out", str(out)]) == 2


def test_bench_mission_recovery_draws_evaluation_seeds_by_the_rule() -> None:
    import argparse

    from server.cli.bench_mission_cmd import recovery_seeds

    args = argparse.Namespace(seeds=[0, 1], eval_seeds=None, site=3)
    assert recovery_seeds(args) == [0, 1]
    args.eval_seeds = 3
    assert recovery_seeds(args) == [protocol_seed("evaluation", "bench mission-recovery/site3", k)
                                    for k in range(3)]
    args.eval_seeds = 0
    with pytest.raises(InvalidInput, match="--eval-seeds"):
        recovery_seeds(args)
