"""Which learned model a "learned" plan reads, and its errors raised at validation."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from server.autonomy.energy_model import FEATURES, ClassCost, ModeCostModel, TerrainFeatureConfig
from server.autonomy.errors import ModeCostModelError
from server.mission.config import MissionConfig
from server.mission.mode_costs import (
    DEFAULT_MODEL_PATH,
    MODEL_ENV,
    mode_cost_model_path,
    mode_cost_provenance,
    mode_costs_for,
)
from server.mission.plan_options import PlanOptions


def _model() -> ModeCostModel:
    classes = tuple(ClassCost(c, f"c{c}", 100.0 + c, 300.0 + c, 3, 3) for c in range(8))
    return ModeCostModel(dict.fromkeys(FEATURES, 1.0), TerrainFeatureConfig().to_dict(), classes,
                         (100.0, 300.0), provenance={"commit": "abc", "date_utc": "today"})


def test_the_model_path_is_the_env_or_the_committed_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(MODEL_ENV, raising=False)
    assert mode_cost_model_path() == DEFAULT_MODEL_PATH
    p = _model().save(tmp_path / "m.json")
    monkeypatch.setenv(MODEL_ENV, str(p))
    assert mode_costs_for("fixed") is None
    model = mode_costs_for("learned")
    assert model is not None and model.classes[3].active_j_per_m == 303.0
    prov = mode_cost_provenance("learned")
    assert prov["model_commit"] == "abc" and len(prov["model_sha256_16"]) == 16
    PlanOptions(mode_cost="learned").validate()
    d = json.loads(p.read_text())
    d["version"] = 0
    p.write_text(json.dumps(d))  # a changed file is read again
    with pytest.raises(ModeCostModelError, match="version"):
        mode_costs_for("learned")


def test_a_bad_choice_or_a_missing_model_fails_validation(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ValueError, match="mode_cost must be one of"):
        PlanOptions(mode_cost="guessed").validate()
    monkeypatch.setenv(MODEL_ENV, str(tmp_path / "none.json"))
    with pytest.raises(ModeCostModelError, match="rover energy learn"):
        MissionConfig(site_id=1, mode_cost="learned").validate()
    MissionConfig(site_id=1).validate()  # "fixed" reads no file
