"""Typed engine exceptions. Each message says what is wrong and what to do about it."""

from __future__ import annotations


class EuropaNavError(Exception):
    """Base class of every engine error; the API maps these to 4xx with the message."""


class InvalidInput(EuropaNavError, ValueError):
    """An argument is malformed (NaN, wrong shape, out of range)."""


class OutsideMap(EuropaNavError):
    """A point or pose lies outside the map bounds."""


class GoalNotTraversable(EuropaNavError):
    """The rover cannot settle at a start or goal pose."""


class MapBuildError(EuropaNavError):
    """A map cannot be built (empty or unreadable cloud, too fine a resolution, bad folder)."""


class PlanningFailed(EuropaNavError):
    """No path was found within the time given."""


class InvalidCampaignSpec(InvalidInput):
    """A campaign spec (YAML/JSON or built-in name) is malformed or names unknown things."""


class CampaignStoreMismatch(EuropaNavError):
    """An output folder already holds results of a different campaign."""


class ModeCostModelError(InvalidInput):
    """A learned mode-cost model file is missing, corrupt, or does not match this code."""
