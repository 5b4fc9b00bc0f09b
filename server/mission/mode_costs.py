"""Which learned mode-cost model a mission or plan uses (``PlanOptions.mode_cost`` "learned").

The model is the JSON file ``rover energy learn`` writes (``server.autonomy.energy_model``).
Its path is ``$EUROPA_MODE_COST_MODEL`` when set, else the model committed with the code,
``DEFAULT_MODEL_PATH`` (learned on the ``modecost-train`` campaign; its provenance names the
runs and commits). A file is read once per path and modification time.
"""

from __future__ import annotations

import hashlib
import os
from functools import lru_cache
from pathlib import Path
from typing import Any

from server.autonomy.energy_model import ModeCostModel

MODEL_ENV = "EUROPA_MODE_COST_MODEL"
DEFAULT_MODEL_PATH = Path(__file__).resolve().parents[1] / "autonomy" / "energy_model" / "learned_mode_costs.json"
"""The committed model (``server/autonomy/energy_model/learned_mode_costs.json``)."""


def mode_cost_model_path() -> Path:
    """The model file a "learned" mode cost reads (``$EUROPA_MODE_COST_MODEL`` or the default)."""
    env = os.environ.get(MODEL_ENV)
    return Path(env) if env else DEFAULT_MODEL_PATH


@lru_cache(maxsize=4)
def _load(path: str, mtime_ns: int) -> tuple[ModeCostModel, str]:
    p = Path(path)
    model = ModeCostModel.load(p)
    return model, hashlib.sha256(p.read_bytes()).hexdigest()[:16]


def _current(path: Path | None = None) -> tuple[ModeCostModel, str]:
    """The model at ``path`` (default: ``mode_cost_model_path()``) and its digest, read once
    per path and modification time."""
    p = path or mode_cost_model_path()
    try:
        mtime = p.stat().st_mtime_ns
    except OSError:
        mtime = -1  # ModeCostModel.load says what is missing
    return _load(str(p), mtime)


def learned_mode_costs(path: Path | None = None) -> ModeCostModel:
    """The learned model (``ModeCostModelError`` if missing, corrupt or mismatched)."""
    return _current(path)[0]


def mode_costs_for(mode_cost: str) -> ModeCostModel | None:
    """The Planner's ``mode_costs`` of a ``PlanOptions.mode_cost``: None for "fixed"."""
    return learned_mode_costs() if mode_cost == "learned" else None


def mode_cost_provenance(mode_cost: str) -> dict[str, Any]:
    """What a result records of its mode costs: the choice and, if learned, the file."""
    if mode_cost != "learned":
        return {"mode_cost": mode_cost}
    model, digest = _current()
    return {"mode_cost": mode_cost, "model_sha256_16": digest,
            "model_learned_at": model.provenance.get("date_utc"),
            "model_commit": model.provenance.get("commit")}
