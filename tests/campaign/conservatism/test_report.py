"""The report: confusion cells and rates on constructed rows, and the files of a tiny real run."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
from server.campaign.conservatism.evaluate import evaluate_samples
from server.campaign.conservatism.figures import pick_examples
from server.campaign.conservatism.hazards import hazard_map, motion_hazards
from server.campaign.conservatism.output import load_run, write_report
from server.campaign.conservatism.report import (
    cell_of,
    confusion,
    failed_at_start,
    false_cases,
    markdown,
    summarize,
)
from server.campaign.conservatism.run import ConservatismRun
from server.campaign.conservatism.sampler import MotionSample
from server.sim.site_map import build_site_map
from server.sim.sites.scenarios import step_site


def _row(index: int, mode: str, accepted: bool | None, outcome: str, hazard: str = "flat",
         reason: str = "") -> dict[str, Any]:
    return {"index": index, "mode": mode, "hazard": hazard, "accepted": accepted, "reason": reason,
            "outcome": outcome, "clean": outcome == "clean" if accepted is not None else None}


ROWS = [_row(0, "passive", True, "clean"), _row(0, "active", True, "hub_snag", "face"),
        _row(1, "passive", False, "clean", "face", "mode"), _row(1, "active", False, "stuck", "face", "face"),
        _row(2, "passive", True, "collapse", "fragile"), _row(2, "active", None, "error", "fragile", "error")]


def test_cells_and_rates() -> None:
    assert [cell_of(r) for r in ROWS] == ["TA", "FA", "FR", "TR", "FA", None]
    c = confusion(ROWS)
    assert c == {"TA": 1, "FA": 2, "FR": 1, "TR": 1, "errors": 1, "n": 5, "fa_rate": 0.6667, "fr_rate": 0.5}
    assert confusion([]) == {"TA": 0, "FA": 0, "FR": 0, "TR": 0, "errors": 0, "n": 0, "fa_rate": None,
                             "fr_rate": None}
    s = summarize(ROWS)
    assert s["by_mode"]["passive"]["FA"] == 1 and s["by_mode"]["active"]["errors"] == 1
    assert s["by_hazard"]["face"]["active"] == {"TA": 0, "FA": 1, "FR": 0, "TR": 1, "errors": 0, "n": 2,
                                                "fa_rate": 1.0, "fr_rate": 0.0}
    assert set(s["by_hazard"]) == {"flat", "face", "fragile"}
    assert s["reject_reasons"] == {"passive": {"mode": {"clean": 1, "failed": 0}},
                                   "active": {"face": {"clean": 0, "failed": 1}}}
    assert s["outcomes"]["passive"]["accepted"] == {"collapse": 1, "clean": 1}
    assert [r["index"] for r in false_cases(ROWS, "FA")] == [0, 2]


@pytest.fixture(scope="module")
def tiny_run() -> ConservatismRun:
    site = step_site(0.3, size_m=8.0)
    tmap = build_site_map(site, seed=0).tmap
    hm = hazard_map(site, SPEC)
    samples = []
    for k, (a, b) in enumerate((((1.5, 4.0), (2.5, 4.0)), ((3.0, 4.0), (3.7, 4.0)))):
        mh = motion_hazards(hm, SPEC, a, b)
        samples.append(MotionSample(k, mh.primary, a, b, mh.flags, mh.primary))
    rows = evaluate_samples(site, tmap, samples, [5, 6], SPEC)
    return ConservatismRun(0, 8.0, "tuning", 0, 0, 0, samples, rows, hm.fractions(), [], site, hm)


def test_a_tiny_run_on_a_step(tiny_run: ConservatismRun) -> None:
    got = [(r["index"], r["mode"], r["hazard"], r["accepted"], r["reason"], r["outcome"]) for r in tiny_run.rows]
    assert {r["start_placed"] for r in tiny_run.rows} == {"settled"}
    assert got == [(0, "passive", "flat", True, "", "clean"), (0, "active", "flat", True, "", "clean"),
                   (1, "passive", "face", False, "mode", "hub_snag"),
                   (1, "active", "face", False, "face", "hub_contact")]
    s = summarize(tiny_run.rows)
    assert s["overall"] == {"TA": 2, "FA": 0, "FR": 0, "TR": 2, "errors": 0, "n": 4, "fa_rate": 0.0, "fr_rate": 0.0}


def test_the_report_files(tiny_run: ConservatismRun, tmp_path: Path) -> None:
    out = write_report(tiny_run, tmp_path / "rep", {"command": "rover bench conservatism", "commit": "abc"})
    d = tmp_path / "rep"
    assert sorted(p.name for p in d.iterdir()) == ["confusion.png", "report.md", "rows.csv", "run.json"]
    assert out["figures"] == {"confusion": "confusion.png"}  # no false accept or reject to picture
    with (d / "rows.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 and "trace" not in rows[0]
    assert [r["outcome"] for r in rows] == ["clean", "clean", "hub_snag", "hub_contact"]
    doc = json.loads((d / "run.json").read_text())
    assert doc["summary"]["overall"]["TR"] == 2 and len(doc["rows"][2]["trace"]["path"]) > 5
    md = (d / "report.md").read_text()
    assert "| passive | 2 | 1 | 0 | 0 | 1 | 0.00 | 0.00 | 0 |" in md
    assert "| face / active | 1 | 0 | 0 | 0 | 1 | - | 0.00 | 0 |" in md
    assert "## False accepts (planner yes, physics failed): 0" in md
    (tmp_path / "file").write_text("x")
    with pytest.raises(Exception, match="not a directory"):
        write_report(tiny_run, tmp_path / "file")


def test_false_cases_get_pictures(tiny_run: ConservatismRun, tmp_path: Path) -> None:
    flipped = [dict(r, accepted=True) if r["index"] == 1 else r for r in tiny_run.rows]
    run = ConservatismRun(**{**tiny_run.__dict__, "rows": flipped})
    out = write_report(run, tmp_path)
    assert out["figures"] == {"confusion": "confusion.png", "FA": "false_accepts.png"}
    assert (tmp_path / "false_accepts.png").stat().st_size > 10_000
    md = markdown(out["meta"], out["summary"], flipped, out["figures"])
    assert "## False accepts (planner yes, physics failed): 2" in md and "![False accepts" in md


def test_failures_at_the_settled_start_are_told_apart() -> None:
    tipped = dict(_row(3, "active", True, "tip_over"), start_tilt_deg=40.0, hub_contact_at_start=False)
    hub = dict(_row(4, "active", False, "hub_snag"), start_tilt_deg=2.0, hub_contact_at_start=True)
    later = dict(_row(5, "active", True, "tip_over"), start_tilt_deg=30.0, hub_contact_at_start=False)
    clean = dict(_row(6, "active", True, "clean"), start_tilt_deg=50.0, hub_contact_at_start=True)
    assert [failed_at_start(r) for r in (tipped, hub, later, clean)] == [True, True, False, False]
    s = summarize([tipped, hub, later, clean])
    assert s["failed_at_start"]["active"] == {"FA": 1, "TR": 1}


def test_a_stored_run_is_read_back(tiny_run: ConservatismRun, tmp_path: Path) -> None:
    write_report(tiny_run, tmp_path, {"command": "rover bench conservatism", "commit": "abc"}, figures=False)
    run, meta = load_run(tmp_path)
    assert run.rows == json.loads(json.dumps(tiny_run.rows)) and run.samples == tiny_run.samples
    assert meta["commit"] == "abc" and run.site is None  # a scenario site is not regenerated
    with pytest.raises(InvalidInput, match="not a conservatism run.json"):
        load_run(tmp_path / "nowhere")
    write_report(run, tmp_path / "again", {**meta, "rewritten_by": {"command": "rover x", "commit": "def"}},
                 figures=False)
    assert "Commit abc. Report rewritten by `rover x` at commit def." in (tmp_path / "again" / "report.md").read_text()


def test_examples_show_each_kind_first() -> None:
    rows = [{"hazard": h, "outcome": o} for h, o in
            (("fragile", "collapse"), ("fragile", "collapse"), ("face", "tip_over"), ("fragile", "collapse"))]
    assert pick_examples(rows, 2) == [rows[0], rows[2]]
    assert pick_examples(rows, 9) == [rows[0], rows[2], rows[1], rows[3]]
