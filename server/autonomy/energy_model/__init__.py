"""A mode penalty learned from the rover's own energy (issue 21).

Driven segments of logged missions (``_segments``) give the energy per metre (eq. 2) of
each mobility mode per terrain class (``_terrain_classes``: slope, roughness, nodule
density), learned with a support rule and back-off to coarser classes (``_learn``), stored as
a JSON file with provenance (``_model``) and turned into per-cell planner weights of a map
(``_cost_grid``).
"""

from server.autonomy.energy_model._cost_grid import (
    ModeCostGrid,
    fixed_cost_grid,
    grid_from_features,
    learned_cost_grid,
)
from server.autonomy.energy_model._learn import MODE_NAMES, LearnConfig, learn_mode_costs
from server.autonomy.energy_model._model import ClassCost, ModeCostModel
from server.autonomy.energy_model._segments import RunTrace, SegmentConfig, Segments, run_segments
from server.autonomy.energy_model._terrain_classes import (
    FEATURES,
    LEVELS,
    UNKNOWN,
    FeatureGrid,
    TerrainFeatureConfig,
    class_at_level,
    class_name,
    classify,
    feature_grid,
    terrain_feature_grid,
)

__all__ = ["FEATURES", "LEVELS", "MODE_NAMES", "UNKNOWN", "ClassCost", "FeatureGrid", "LearnConfig",
           "ModeCostGrid", "ModeCostModel", "RunTrace", "SegmentConfig", "Segments",
           "TerrainFeatureConfig", "class_at_level", "class_name", "classify", "feature_grid",
           "fixed_cost_grid", "grid_from_features", "learn_mode_costs", "learned_cost_grid",
           "run_segments", "terrain_feature_grid"]
