"""Sampling-based rover path planning on settled poses (paper II-C), OMPL 1.7.0."""

from server.autonomy.planner.motion import MotionChecker, MotionConfig
from server.autonomy.planner.planner import Planner
from server.autonomy.planner.worker import plan_in_subprocess
from server.autonomy.planner_names import PLANNER_CLASSES, PLANNER_NAMES

__all__ = ["PLANNER_CLASSES", "PLANNER_NAMES", "MotionChecker", "MotionConfig", "Planner", "plan_in_subprocess"]
