"""Where eq. (2)'s joint energy goes: by joint group, by term and by what the rover was doing.

Eq. (2)'s summand ``I^2 w + I k_emf N omega`` splits into two terms:

- ``copper``: ``I^2 w``, the winding loss, paid whenever a joint carries torque, moving or
  not (a limb joint holding the rover up pays it while the rover stands);
- ``mech``: ``I k_emf N omega``, the mechanical power at the joint. Eq. (2) sums it signed,
  so a joint driven backwards by its load (a wheel braking downhill, a limb lowering the
  body) subtracts from the total; it is kept as its positive and negative parts
  (``mech_pos``, ``mech_neg``).

Joint groups: ``limb`` (hip, knee and ankle pitch of all four limbs), ``steer`` and
``wheel``. Activities: the navigator's tick phase (``NavTick.phase``: steer, drive, reached,
plan, stop, backing, cool, ...), so turning on the spot, driving and standing are told
apart. Energies in J, times in s.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_io import N_JOINTS, N_LIMBS

JOINT_GROUPS: dict[str, tuple[int, ...]] = {"limb": (0, 1, 2), "steer": (3,), "wheel": (4,)}
"""Joint columns (JOINT_NAMES order) of each group."""
TERMS: tuple[str, ...] = ("copper", "mech_pos", "mech_neg")
"""The terms of eq. (2)'s summand kept apart (see module docstring)."""
_N = len(JOINT_GROUPS) * len(TERMS)


class EnergyBreakdown:
    """Accumulates eq. (2) by activity x joint group x term, and the time of each activity.

    Args:
        resistance_ohm: (4, 5) winding resistance per joint.
        nm_per_a: (4, 5) ``k_emf * N`` per joint (joint torque per motor ampere, N m / A).
    """

    def __init__(self, resistance_ohm: np.ndarray, nm_per_a: np.ndarray) -> None:
        self._r = np.asarray(resistance_ohm, dtype=float)
        self._kn = np.asarray(nm_per_a, dtype=float)
        if self._r.shape != (N_LIMBS, N_JOINTS) or self._kn.shape != (N_LIMBS, N_JOINTS):
            raise InvalidInput("EnergyBreakdown needs (4, 5) resistance and k_emf * N arrays")
        self._energy: dict[str, np.ndarray] = {}
        self._time: dict[str, float] = {}

    def add(self, activity: str, currents_a: np.ndarray, joint_rates_rad_s: np.ndarray,
            dt: float) -> None:
        """Add one step of ``dt`` s spent in ``activity`` at these (4, 5) currents and rates."""
        i = np.asarray(currents_a, dtype=float)
        w = np.asarray(joint_rates_rad_s, dtype=float)
        copper = i * i * self._r * dt
        mech = i * self._kn * w * dt
        row = np.empty(_N)
        k = 0
        for cols in JOINT_GROUPS.values():
            m = mech[:, cols]
            row[k] = copper[:, cols].sum()
            row[k + 1] = m[m > 0].sum()
            row[k + 2] = m[m < 0].sum()
            k += len(TERMS)
        if activity not in self._energy:
            self._energy[activity] = np.zeros(_N)
            self._time[activity] = 0.0
        self._energy[activity] += row
        self._time[activity] += dt

    @property
    def total_j(self) -> float:
        """All activities, groups and terms (J): eq. (2)'s numerator."""
        return float(sum(e.sum() for e in self._energy.values()))

    def to_dict(self) -> dict[str, Any]:
        """``{"activities": {name: {"time_s", "<group>_<term>_j", ...}}}`` (JSON-ready)."""
        out: dict[str, dict[str, float]] = {}
        for name, e in sorted(self._energy.items()):
            row: dict[str, float] = {"time_s": float(self._time[name])}
            k = 0
            for group in JOINT_GROUPS:
                for term in TERMS:
                    row[f"{group}_{term}_j"] = float(e[k])
                    k += 1
            out[name] = row
        return {"activities": out}
