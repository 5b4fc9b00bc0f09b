"""The mode-cost model file: provenance round trip and clear errors for bad files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from server.autonomy.energy_model import (
    UNKNOWN,
    FeatureGrid,
    ModeCostModel,
    Segments,
    fixed_cost_grid,
    grid_from_features,
    learn_mode_costs,
    run_segments,
)
from server.autonomy.errors import ModeCostModelError
from tests.autonomy.energy_model.synthetic import drive, feature_grid


@pytest.fixture(scope="module")
def model() -> ModeCostModel:
    grid = feature_grid()
    seg = Segments.concat([run_segments(drive(f"camp:t{m}{y}{k}", m, y, seed=10 + k), grid)
                           for m in (0, 1) for y in (2.5, 7.5) for k in range(2)])
    prov = {"runs": [{"run": "camp:t0", "seed": 10, "commit": "abc123"}], "commit": "def456",
            "date_utc": "2026-12-16T23:00:00Z", "energy_model_commits": ["abc123"]}
    return learn_mode_costs(seg, provenance=prov)


def test_the_file_keeps_the_costs_and_their_provenance(model: ModeCostModel, tmp_path: Path) -> None:
    path = model.save(tmp_path / "m.json")
    back = ModeCostModel.load(path)
    assert back == ModeCostModel.from_dict(json.loads(path.read_text()))
    np.testing.assert_allclose(back.table(), model.table())
    assert back.provenance["runs"][0]["seed"] == 10 and back.provenance["commit"] == "def456"
    assert back.provenance["energy_model_commits"] == ["abc123"]
    assert back.thresholds == model.thresholds and len(back.support) == len(model.support)
    assert not (tmp_path / "m.json.tmp").exists()


def _write(tmp_path: Path, d: object) -> Path:
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(d))
    return p


def test_bad_files_are_refused_naming_the_problem(model: ModeCostModel, tmp_path: Path) -> None:
    with pytest.raises(ModeCostModelError, match="no mode-cost model at .*rover energy learn"):
        ModeCostModel.load(tmp_path / "missing.json")
    (tmp_path / "trunc.json").write_text(json.dumps(model.to_dict())[:100])
    with pytest.raises(ModeCostModelError, match="unreadable"):
        ModeCostModel.load(tmp_path / "trunc.json")
    good = model.to_dict()
    with pytest.raises(ModeCostModelError, match="is not a"):
        ModeCostModel.load(_write(tmp_path, {**good, "format": "something else"}))
    with pytest.raises(ModeCostModelError, match="format version 99"):
        ModeCostModel.load(_write(tmp_path, {**good, "version": 99}))
    with pytest.raises(ModeCostModelError, match="terrain features"):
        ModeCostModel.load(_write(tmp_path, {**good, "feature_config": {**good["feature_config"],
                                                                         "window_m": 3.0}}))
    with pytest.raises(ModeCostModelError, match="corrupt"):
        ModeCostModel.load(_write(tmp_path, {k: v for k, v in good.items() if k != "thresholds"}))
    with pytest.raises(ModeCostModelError, match="8 classes"):
        ModeCostModel.load(_write(tmp_path, {**good, "classes": good["classes"][:5]}))
    neg = [dict(c) for c in good["classes"]]
    neg[3]["active_j_per_m"] = -1.0
    with pytest.raises(ModeCostModelError, match="finite number > 0"):
        ModeCostModel.load(_write(tmp_path, {**good, "classes": neg}))


def test_the_cost_grid_reads_the_class_under_each_cell(model: ModeCostModel) -> None:
    fg = feature_grid()
    values = fg.values.copy()
    values[:, 0, 0] = np.nan  # an unobserved cell takes the mode's overall cost
    grid = grid_from_features(model, FeatureGrid(fg.x0, fg.y0, fg.resolution_m, values))
    w = model.weights()
    assert grid.classes is not None and grid.classes[0, 0] == UNKNOWN
    assert grid.at(np.array([0.0]), np.array([0.0]), np.array([1]))[0] == w[1, -1]
    steep_rough = grid.at(np.array([15.0]), np.array([8.0]), np.array([0, 1]))
    np.testing.assert_allclose(steep_rough, w[:, 0b111])
    assert grid.weights.min() >= 1.0
    fixed = fixed_cost_grid(5.0)
    assert fixed.at(np.array([-50.0, 1e4]), np.array([3.0, 3.0]), np.array([0, 1])).tolist() == [1.0, 5.0]
