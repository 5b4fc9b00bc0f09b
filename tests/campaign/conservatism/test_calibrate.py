"""The calibration tool on a tiny stored sample set: re-judged verdicts, the rule's choice."""

from __future__ import annotations

import json
import math

import pytest

from server.autonomy.errors import InvalidInput
from server.campaign.conservatism.calibrate import (
    DEFAULT_GRID,
    calibrate,
    candidates,
    parse_grid,
)
from server.campaign.conservatism.sampler import MotionSample
from tests.autonomy.terrain_fixtures import KERB_Y_M, kerb_map

SITE, SEED, SIZE = 1, 12345, 4.0  # a tuning seed (< 2**31)

SAMPLES = [
    MotionSample(0, "flat", (0.9, 1.0), (2.4, 1.0), {"flat": True}, "flat"),
    MotionSample(1, "step", (0.9, KERB_Y_M), (2.4, KERB_Y_M), {"step": True}, "step"),
    MotionSample(2, "flat", (0.9, 3.0), (2.0, 3.0), {"flat": True}, "flat"),
]
OUTCOMES = {0: "clean", 1: "hub_contact", 2: "error"}
"""What the physics did (stored): sample 1's hubs touched the kerb; sample 2's chunk failed."""


def _store(tmp_path, seed: int = SEED):
    rows = []
    for s in SAMPLES:
        for mode in ("passive", "active"):
            out = OUTCOMES[s.index]
            rows.append({"index": s.index, "stratum": s.stratum, "hazard": s.hazard, "mode": mode,
                         "start_x": s.start_xy[0], "start_y": s.start_xy[1], "end_x": s.end_xy[0],
                         "end_y": s.end_xy[1], "accepted": None if out == "error" else True,
                         "reason": "error" if out == "error" else "", "outcome": out,
                         "clean": None if out == "error" else out == "clean"})
    meta = {"site": SITE, "site_seed": seed, "size_m": SIZE, "seeds_kind": "tuning", "index": 0,
            "samples": len(SAMPLES)}
    (tmp_path / "run.json").write_text(json.dumps({"meta": meta, "samples": [s.to_dict() for s in SAMPLES],
                                                   "rows": rows}))
    return tmp_path


@pytest.fixture(scope="module")
def maps():
    return {(SITE, SEED, SIZE): kerb_map()}


def test_the_hub_test_turns_the_kerb_false_accepts_into_true_rejects(tmp_path, maps) -> None:
    grid = {"hub_clearance_m": (-math.inf, 0.03, 0.06)}
    out = calibrate([_store(tmp_path)], grid, "fit", maps=maps)
    base = out["baseline"]
    assert (base["TA"], base["FA"], base["FR"], base["TR"], base["errors"]) == (2, 2, 0, 0, 2)
    assert base["stored_verdict_mismatches"] == 0  # the stored verdicts are the baseline's
    assert base["fa_outcomes"] == {"hub_contact": 2}
    c = out["candidates"]
    assert [x["params"] for x in c] == [{"hub_clearance_m": "off"}, {"hub_clearance_m": 0.03},
                                        {"hub_clearance_m": 0.06}]
    assert (c[1]["TA"], c[1]["FA"], c[1]["FR"], c[1]["TR"]) == (2, 0, 0, 2)
    # 0.06 m is more than a level hub has (0.055 m): flat ground is refused too, past the bound
    assert (c[2]["TA"], c[2]["FA"], c[2]["FR"], c[2]["TR"]) == (0, 0, 2, 2) and c[2]["fr_rate"] == 1.0
    chosen = out["chosen"]
    assert chosen["index"] == 1 and chosen["params"] == {"hub_clearance_m": 0.03}
    assert chosen["changes_from_baseline"] == {"FA->TR": 2}
    assert chosen["reasons"] == {"hub": 2}
    assert chosen["by_hazard_mode"]["step/active"] == {"TA": 0, "FA": 0, "FR": 0, "TR": 1, "error": 0}
    assert all(x["errors"] == 2 for x in c)  # the failed chunk stays counted, apart


def test_the_protocol_keeps_fitting_and_validation_apart(tmp_path, maps) -> None:
    run = _store(tmp_path)
    with pytest.raises(InvalidInput, match="evaluation runs only"):
        calibrate([run], {"hub_clearance_m": (-math.inf,)}, "validate", maps=maps)
    with pytest.raises(InvalidInput, match="not a conservatism run.json"):
        calibrate([tmp_path / "nowhere"], {"hub_clearance_m": (-math.inf,)}, "fit", maps=maps)


def test_grid_parsing_and_order() -> None:
    assert parse_grid([]) == DEFAULT_GRID
    g = parse_grid(["hub_clearance_m=off,0.02", "face_slope_deg=35,30"])
    assert g == {"hub_clearance_m": (-math.inf, 0.02), "face_slope_deg": (35.0, 30.0)}
    assert candidates(g)[:2] == [{"hub_clearance_m": -math.inf, "face_slope_deg": 35.0},
                                 {"hub_clearance_m": -math.inf, "face_slope_deg": 30.0}]
    assert len(candidates(DEFAULT_GRID)) == math.prod(len(v) for v in DEFAULT_GRID.values())
    with pytest.raises(InvalidInput, match="not a float RoverSpec field"):
        parse_grid(["wheel_count=4"])
    with pytest.raises(InvalidInput, match="field=value1"):
        parse_grid(["hub_clearance_m"])
    with pytest.raises(InvalidInput, match="not a number"):
        parse_grid(["hub_clearance_m=abc"])
