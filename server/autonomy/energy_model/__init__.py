"""A mode penalty learned from the rover's own energy (issue 21).

Driven segments of logged missions (``_segments``) give the energy per metre (eq. 2) of
each mobility mode per terrain class (``_classes``; computed by ``terrain_features``: slope,
roughness, nodule density), learned with a support rule and back-off to coarser classes (``_learn``), stored as
a JSON file with provenance (``_model``) and turned into per-cell planner weights of a map
(``_cost_grid``, ``terrain_features.learned_cost_grid``). The package imports numpy only;
``terrain_features`` (scipy) is imported by name where features are computed.
"""

from server.autonomy.energy_model._classes import (
    FEATURES,
    LEVELS,
    UNKNOWN,
    FeatureGrid,
    TerrainFeatureConfig,
    class_at_level,
    class_name,
    classify,
)
from server.autonomy.energy_model._cost_grid import (
    ModeCostGrid,
    fixed_cost_grid,
    grid_from_features,
)
from server.autonomy.energy_model._learn import MODE_NAMES, LearnConfig, learn_mode_costs
from server.autonomy.energy_model._model import ClassCost, ModeCostModel
from server.autonomy.energy_model._segments import RunTrace, SegmentConfig, Segments, run_segments

__all__ = ["FEATURES", "LEVELS", "MODE_NAMES", "UNKNOWN", "ClassCost", "FeatureGrid", "LearnConfig",
           "ModeCostGrid", "ModeCostModel", "RunTrace", "SegmentConfig", "Segments",
           "TerrainFeatureConfig", "class_at_level", "class_name", "classify",
           "fixed_cost_grid", "grid_from_features", "learn_mode_costs", "run_segments"]
