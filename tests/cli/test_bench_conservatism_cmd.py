"""``rover bench conservatism`` end to end: one sample through the campaign's process pool."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from server.autonomy.seeds import protocol_seed
from server.cli.main import run

ROOT = Path(__file__).resolve().parents[2]


def _rover(tmp: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT), EUROPA_MAP_CACHE=str(tmp / "maps"))
    return subprocess.run([sys.executable, "-m", "server.cli.main", "bench", "conservatism", *args],
                          capture_output=True, text=True, env=env, cwd=tmp, timeout=900, check=False)


def test_one_sample_on_a_small_site(tmp_path: Path) -> None:
    out = _rover(tmp_path, "--site", "1", "--size", "8", "--samples", "1", "--seeds", "tuning",
                 "--workers", "1", "--no-figures", "--json")
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["bench"] == "conservatism" and d["seeds_kind"] == "tuning" and d["errors"] == []
    assert d["site_seed"] == protocol_seed("tuning", "bench conservatism/site1", 0)
    assert d["sample_seed"] == protocol_seed("tuning", "bench conservatism/site1/samples", 0)
    assert (d["samples"], d["rows"], d["summary"]["overall"]["n"]) == (1, 2, 2)
    rep = tmp_path / "conservatism-site1-tuning0"
    assert d["out"] == rep.name and sorted(p.name for p in rep.iterdir()) == ["report.md", "rows.csv", "run.json"]
    rows = json.loads((rep / "run.json").read_text())["rows"]
    assert [r["mode"] for r in rows] == ["passive", "active"]
    assert rows[0]["sim_seed"] == protocol_seed("tuning", "bench conservatism/site1/sim/0", 0)
    assert all(r["outcome"] != "error" and r["sim_s"] > 0 for r in rows)


def test_bad_counts_fail_before_any_work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("EUROPA_MAP_CACHE", str(tmp_path / "maps"))
    for flag, value in (("--samples", "0"), ("--chunk", "0"), ("--index", "-1")):
        assert run(["bench", "conservatism", flag, value]) == 2
        assert f"{flag} must be an integer" in capsys.readouterr().err
    assert not (tmp_path / "maps").exists()
