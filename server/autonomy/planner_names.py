"""The planners ``Planner.plan`` accepts, by name, and the default one (no OMPL import).

Every surface that offers a planner (API schemas, CLI options, the console's dropdown,
campaign specs) takes its choices from ``PLANNER_NAMES`` and its default from
``DEFAULT_PLANNER``; ``server.autonomy.planner.ompl_problem`` maps the names to classes.
"""

from __future__ import annotations

PLANNER_CLASSES: dict[str, str] = {
    "abitstar": "ABITstar",
    "bitstar": "BITstar",
    "aitstar": "AITstar",
    "eitstar": "EITstar",
    "rrtstar": "RRTstar",
    "rrtconnect": "RRTConnect",
}
"""Planner names accepted by ``Planner.plan`` and their OMPL classes."""

PLANNER_NAMES: tuple[str, ...] = tuple(PLANNER_CLASSES)
DEFAULT_PLANNER = "abitstar"
"""ABIT*, the paper's planner."""
