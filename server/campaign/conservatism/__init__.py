"""The conservatism report (issue 21): where the planner's model of the rover is wrong.

Stratified short motions over a site's true hazard classes (``hazards``, ``sampler``), each
judged by the planner's motion validator (``verdict``) and driven in PyBullet
(``server.sim.motion_run``, ``outcome``) in both mobility modes (``evaluate``), in chunks over
the campaign backends (``run``); the confusion matrices, CSV, Markdown and figures
(``report``, ``figures``, ``output``). ``rover bench conservatism`` runs it.

Only the light parts are re-exported here; ``verdict`` (ompl), ``evaluate`` and ``run``
(pybullet) load with their own modules.
"""

from server.campaign.conservatism.hazards import (
           HAZARD_CLASSES,
           HazardMap,
           HazardRules,
           hazard_map,
           motion_hazards,
)
from server.campaign.conservatism.outcome import OUTCOMES, OutcomeThresholds, classify_outcome
from server.campaign.conservatism.sampler import MotionSample, stratified_samples

__all__ = ["HAZARD_CLASSES", "OUTCOMES", "HazardMap", "HazardRules", "MotionSample", "OutcomeThresholds",
           "classify_outcome", "hazard_map", "motion_hazards", "stratified_samples"]
