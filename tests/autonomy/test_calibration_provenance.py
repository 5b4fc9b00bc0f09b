"""Every calibrated RoverSpec default carries its provenance: value, tuning runs, commit, date."""

from __future__ import annotations

import dataclasses
import math
import re

from server.autonomy.rover_spec import CALIBRATION_PROVENANCE, DEFAULT_SPEC, RoverSpec
from server.autonomy.seeds import protocol_seed, seed_kind


def test_each_calibrated_default_is_the_recorded_value_with_its_runs_commit_and_date() -> None:
    fields = {f.name for f in dataclasses.fields(RoverSpec)}
    assert set(CALIBRATION_PROVENANCE) == {"hub_clearance_m", "face_slope_deg", "step_climb_active_m"}
    for name, prov in CALIBRATION_PROVENANCE.items():
        assert name in fields
        assert getattr(DEFAULT_SPEC, name) == prov["value"], name  # the default is the recorded one
        assert prov["fitted"] != prov["before"]
        # a default is the fitted value, or the one before with the reason it was backed off
        assert prov["value"] == prov["fitted"] or (prov["value"] == prov["before"] and prov["backed_off"])
        assert re.fullmatch(r"[0-9a-f]{7,40}", str(prov["fit_commit"]))
        assert re.fullmatch(r"\d{4}-\d{2}-\d{2}", str(prov["date_utc"]))
        assert "conservatism-calibrate" in str(prov["command"]) and "--purpose fit" in str(prov["command"])
        runs = prov["tuning_runs"]
        assert isinstance(runs, tuple) and runs
        for run in runs:
            assert isinstance(run, dict)
            # fitted on tuning seeds only, by the written rule (never an evaluation seed)
            seed = protocol_seed("tuning", f"bench conservatism/site{run['site']}", int(run["index"]))
            assert run["site_seed"] == seed and seed_kind(seed) == "tuning"
            assert "--seeds tuning" in str(run["command"]) and re.fullmatch(r"[0-9a-f]{7,40}", str(run["code"]))


def test_the_hub_test_was_fitted_and_backed_off_to_off() -> None:
    hub = CALIBRATION_PROVENANCE["hub_clearance_m"]
    assert hub["before"] == -math.inf == DEFAULT_SPEC.hub_clearance_m
    assert hub["fitted"] == 0.0 and "planning success" in str(hub["backed_off"])
