"""The learned mode-cost model and its file (JSON, with provenance).

A model holds, per terrain class (``_classes``: 8 classes of slope x roughness x
nodule density), the energy per metre (eq. 2, J/m) of driving it in each mode, the level each
estimate came from (3 = its own class; fewer: a coarser class, the data being too thin), the
feature thresholds and feature settings that define the classes, the support table behind
each estimate, and where it came from (``provenance``: runs with their seeds and the commits
that computed their energy, the learner's commit, the date, the command).

The planner's cost weight of a mode on a class is its J/m over the smallest J/m of the model
(``weights``), so every weight is >= 1 and straight-line distance stays an admissible
heuristic. ``load`` raises ``ModeCostModelError`` naming the problem for a missing,
unreadable or corrupt file, another format version, or feature settings this code does not
compute.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from server.autonomy.energy_model._classes import (
    FEATURES,
    LEVELS,
    TerrainFeatureConfig,
)
from server.autonomy.errors import ModeCostModelError

FORMAT = "europa-nav mode-cost model"
VERSION = 1
LEARN_HINT = "learn one with `rover energy learn --runs <campaign folder> --out <file>`"


@dataclass(frozen=True)
class ClassCost:
    """One terrain class: its code (0..7), name, and J/m per mode with the level it came from."""

    code: int
    name: str
    passive_j_per_m: float
    active_j_per_m: float
    passive_level: int
    active_level: int


@dataclass(frozen=True)
class ModeCostModel:
    """Energy per metre by mode and terrain class (see module docstring).

    Attributes:
        thresholds: Feature -> the value above which it is "hi".
        feature_config: ``TerrainFeatureConfig.to_dict()`` the classes were computed with.
        classes: The 8 ``ClassCost``, by code.
        overall_j_per_m: (passive, active) J/m over all terrain (level 0).
        support: Rows of (mode, level, class, segments, distance_m, runs, j_per_m, ci90, ...).
        learn_config: The support rule and bootstrap used.
        provenance: Runs, commits, date, command.
    """

    thresholds: dict[str, float]
    feature_config: dict[str, float]
    classes: tuple[ClassCost, ...]
    overall_j_per_m: tuple[float, float]
    support: tuple[dict[str, Any], ...] = ()
    learn_config: dict[str, Any] = field(default_factory=dict)
    provenance: dict[str, Any] = field(default_factory=dict)

    def table(self) -> np.ndarray:
        """(2, 8) J/m: row 0 passive, row 1 active, column = class code."""
        return np.array([[c.passive_j_per_m for c in self.classes],
                         [c.active_j_per_m for c in self.classes]])

    def weights(self) -> np.ndarray:
        """(2, 9) planner cost weights (J/m over the model's smallest J/m, so >= 1): columns
        0..7 by class code, column 8 (index ``UNKNOWN``) the overall J/m of the mode."""
        t = np.concatenate([self.table(), np.array(self.overall_j_per_m).reshape(2, 1)], axis=1)
        return t / t.min()

    def threshold_array(self) -> np.ndarray:
        return np.array([self.thresholds[f] for f in FEATURES])

    def features(self) -> TerrainFeatureConfig:
        return TerrainFeatureConfig(**self.feature_config)

    def to_dict(self) -> dict[str, Any]:
        return {"format": FORMAT, "version": VERSION, "thresholds": dict(self.thresholds),
                "feature_config": dict(self.feature_config),
                "classes": [asdict(c) for c in self.classes],
                "overall_j_per_m": {"passive": self.overall_j_per_m[0],
                                    "active": self.overall_j_per_m[1]},
                "support": list(self.support), "learn_config": dict(self.learn_config),
                "provenance": dict(self.provenance)}

    def save(self, path: str | Path) -> Path:
        """Write the model as JSON, atomically (a temporary file renamed over ``path``)."""
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_name(p.name + ".tmp")
        tmp.write_text(json.dumps(self.to_dict(), indent=1) + "\n")
        os.replace(tmp, p)
        return p

    @classmethod
    def from_dict(cls, d: Any, source: str = "the model") -> ModeCostModel:
        """The model of a decoded file (``ModeCostModelError`` naming what is wrong)."""
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise ModeCostModelError(f"{source} is not a {FORMAT!r} file; {LEARN_HINT}")
        if d.get("version") != VERSION:
            raise ModeCostModelError(f"{source} has format version {d.get('version')!r}, this code "
                                     f"reads version {VERSION}; {LEARN_HINT} again")
        want = TerrainFeatureConfig().to_dict()
        if d.get("feature_config") != want:
            raise ModeCostModelError(
                f"{source} was learned with terrain features {d.get('feature_config')}, this code "
                f"computes {want}: its classes mean other terrain; {LEARN_HINT} again")
        try:
            thresholds = {f: float(d["thresholds"][f]) for f in FEATURES}
            classes = tuple(ClassCost(**c) for c in d["classes"])
            overall = (float(d["overall_j_per_m"]["passive"]), float(d["overall_j_per_m"]["active"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise ModeCostModelError(f"{source} is corrupt ({type(exc).__name__}: {exc}); "
                                     f"{LEARN_HINT}") from exc
        if [c.code for c in classes] != list(range(2 ** LEVELS)):
            raise ModeCostModelError(f"{source} is corrupt: it needs the {2 ** LEVELS} classes "
                                     f"0..{2 ** LEVELS - 1} in order; {LEARN_HINT}")
        vals = [*overall, *(v for c in classes for v in (c.passive_j_per_m, c.active_j_per_m))]
        if not all(isinstance(v, float) and math.isfinite(v) and v > 0 for v in vals) or \
                not all(math.isfinite(t) for t in thresholds.values()):
            raise ModeCostModelError(f"{source} is corrupt: every energy per metre must be a "
                                     f"finite number > 0 J/m; {LEARN_HINT}")
        return cls(thresholds, dict(d["feature_config"]), classes, overall,
                   tuple(d.get("support", ())), dict(d.get("learn_config", {})),
                   dict(d.get("provenance", {})))

    @classmethod
    def load(cls, path: str | Path) -> ModeCostModel:
        """Read a model file (``ModeCostModelError`` if missing, unreadable or corrupt)."""
        p = Path(path)
        if not p.is_file():
            raise ModeCostModelError(f"no mode-cost model at {p}; {LEARN_HINT}")
        try:
            d = json.loads(p.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ModeCostModelError(f"mode-cost model {p} is unreadable ({exc}); {LEARN_HINT}") from exc
        return cls.from_dict(d, f"mode-cost model {p}")
