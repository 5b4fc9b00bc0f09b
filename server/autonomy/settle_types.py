"""Result types of rover settling (paper II-C): reasons, modes and the batched result."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from server.autonomy.path import Mode


class SettleReason(IntEnum):
    """Why a pose settles or not (codes stored in ``SettleResult.reason``)."""

    OK = 0
    UNOBSERVED = 1
    LIMB_SATURATION = 2
    BODY_COLLISION = 3
    OVERHANG = 4
    TOO_STEEP = 5
    OUTSIDE_MAP = 6

    @property
    def label(self) -> str:
        return self.name.lower()


MODE_PASSIVE = 0
MODE_ACTIVE = 1
MODE_BY_CODE: tuple[Mode, Mode] = (Mode.PASSIVE, Mode.ACTIVE)


@dataclass
class SettleResult:
    """Settling of N poses. Frames: G is the map frame (z up), R the rover frame.

    Attributes:
        ok: (N,) bool, the pose settles.
        reason: (N,) int8 ``SettleReason`` codes.
        world_from_rover: (N, 4, 4) settled chassis pose (z at the nominal body height,
            clamped into the safe window); NaN where the settle failed before a pose existed.
        contacts_world: (N, 4, 3) wheel contact points in G (bottom of each wheel sphere,
            directly below its centre), limbs 1..4; NaN where no contact was found.
        body_z_min_m: (N,) lowest safe height of R's origin in G (m).
        body_z_max_m: (N,) highest safe height of R's origin in G (m).
        mode: (N,) int8 mode codes (0 passive, 1 active; see ``MODE_BY_CODE``).
        contact_spread_m: (N,) highest minus lowest contact z (m).
        wheel_centres_world: (N, 4, 3) settled wheel sphere centres in G.
    """

    ok: np.ndarray
    reason: np.ndarray
    world_from_rover: np.ndarray
    contacts_world: np.ndarray
    body_z_min_m: np.ndarray
    body_z_max_m: np.ndarray
    mode: np.ndarray
    contact_spread_m: np.ndarray
    wheel_centres_world: np.ndarray

    def __len__(self) -> int:
        return int(self.ok.shape[0])

    def reasons(self) -> list[SettleReason]:
        return [SettleReason(int(r)) for r in self.reason]

    def modes(self) -> list[Mode]:
        return [MODE_BY_CODE[int(m)] for m in self.mode]

    @staticmethod
    def concat(parts: list[SettleResult]) -> SettleResult:
        """Results of several batches, in order, as one."""
        return SettleResult(*(np.concatenate([getattr(p, f) for p in parts]) for f in _FIELDS))

    def subset(self, index: np.ndarray) -> SettleResult:
        """The results at ``index`` (bool mask or integer indices)."""
        return SettleResult(*(getattr(self, f)[index] for f in _FIELDS))


_FIELDS = ("ok", "reason", "world_from_rover", "contacts_world", "body_z_min_m",
           "body_z_max_m", "mode", "contact_spread_m", "wheel_centres_world")
