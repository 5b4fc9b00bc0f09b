"""Which mobility modes a plan may use: both, passive only, or active suspension only.

The planner settles every pose once; the settle result says which mode the pose needs
(passive when the limbs can stay locked, active when the contact heights spread more than
``RoverSpec.active_suspension_threshold_m``). A mode policy turns that into validity and
into the mode the rover drives the pose in:

- ``BOTH`` (``modes=2``, the paper's two-mode planner): every settled pose is valid and keeps
  its own mode; the cost weights active poses by ``active_suspension_cost_weight``.
- ``PASSIVE_ONLY`` (``modes=1, single_mode="passive"``): poses that need active suspension
  are invalid, so the path keeps to ground the locked limbs can cross.
- ``ACTIVE_ONLY`` (``modes=1, single_mode="active"``, the paper's single-mode trials,
  paper V): every settled pose is valid and is driven in active suspension, so every metre
  costs the active weight and the tracker runs the suspension controller throughout.
  A pose that settles with locked limbs is also a valid active-suspension pose: the
  controller can hold the nominal stance.
"""

from __future__ import annotations

from enum import StrEnum

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.settle_types import MODE_ACTIVE

SINGLE_MODES = ("passive", "active")
"""Allowed ``single_mode`` values: the one mode a ``modes=1`` plan uses."""
DEFAULT_SINGLE_MODE = "active"
"""The mode of a ``modes=1`` plan unless one is named: active suspension throughout, as the
paper's single-mode trials drove. Every surface (Planner, API, CLI, console, campaigns)
defaults to this one value."""
MODE_COUNTS = (1, 2)
"""Allowed ``modes``: 1 (one mode, ``single_mode``) or 2 (the planner picks per pose)."""
DEFAULT_MODES = 2


class ModePolicy(StrEnum):
    """The modes a plan may use (see the module docstring)."""

    BOTH = "both"
    PASSIVE_ONLY = "passive"
    ACTIVE_ONLY = "active"

    @classmethod
    def from_modes(cls, modes: int, single_mode: str = DEFAULT_SINGLE_MODE) -> ModePolicy:
        """The policy of ``modes`` (1 or 2) and, for ``modes=1``, ``single_mode``.

        Raises:
            InvalidInput: ``modes`` is not 1 or 2, or ``single_mode`` is not one of
                ``SINGLE_MODES``.
        """
        if modes not in (1, 2):
            raise InvalidInput(f"modes must be 1 (one mode) or 2 (passive + active), got {modes}")
        if single_mode not in SINGLE_MODES:
            raise InvalidInput(
                f"single_mode must be one of {SINGLE_MODES} (the mode a modes=1 plan uses), "
                f"got {single_mode!r}"
            )
        if modes == 2:
            return cls.BOTH
        return cls.ACTIVE_ONLY if single_mode == "active" else cls.PASSIVE_ONLY

    def allowed(self, ok: np.ndarray, mode: np.ndarray) -> np.ndarray:
        """(N,) validity of settled poses under this policy.

        Args:
            ok: (N,) the pose settles.
            mode: (N,) settled mode codes (``MODE_ACTIVE`` where active suspension is needed).
        """
        if self is ModePolicy.PASSIVE_ONLY:
            return ok & (mode != MODE_ACTIVE)
        return ok.copy()

    def driven(self, mode: np.ndarray) -> np.ndarray:
        """(N,) int8 mode codes the rover drives the poses in under this policy."""
        if self is ModePolicy.ACTIVE_ONLY:
            return np.full(mode.shape, MODE_ACTIVE, dtype=np.int8)
        return mode.astype(np.int8, copy=False)
