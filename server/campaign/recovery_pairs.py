"""Recovery pairs: the same seeded trial with recovery off and on (issue 6's must-show).

Trial k of every cell on a site shares its seed, so a cell run with ``recovery: [true,
false]`` gives pairs: the same site, goals and configuration, once with each setting. A pair
counts for recovery when its no-recovery run disengaged on a snag (ended on one, or needed
an operator's intervention for one; ``SNAG_KINDS``: a hub or wheel
stuck, the events recovery backs away from); it is saved when the recovery run of the same
seed completed. Collapse-ended pairs are counted apart: recovery handles a wheel through the
crust too, but the must-show is about snags.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from server.autonomy.navigator import SNAG_KINDS
from server.campaign.aggregate import TrialRow
from server.campaign.table1 import config_label


@dataclass(frozen=True)
class RecoveryPair:
    """One seed of one configuration, run without and with recovery."""

    site: str
    configuration: str
    seed: int
    off: TrialRow
    on: TrialRow

    @property
    def snag_ended(self) -> bool:
        """The no-recovery run disengaged on a snag kind: it ended on one or, with the
        simulated interventions (``server.mission.intervention``), an operator freed it
        from one (any of its failure events is a snag)."""
        if self.off.status == "failed" and self.off.failure_kind in SNAG_KINDS:
            return True
        return bool(self.off.interventions) and any(k in SNAG_KINDS for k in self.off.event_kinds)

    @property
    def collapse_ended(self) -> bool:
        return self.off.status == "failed" and self.off.failure_kind == "collapse"

    @property
    def saved(self) -> bool:
        """The recovery run of the same seed completed."""
        return self.on.status == "completed"


def recovery_pairs(rows: Sequence[TrialRow]) -> list[RecoveryPair]:
    """Pairs of counted trials with the same site, configuration and seed, one with recovery
    and one without, ordered by site, configuration and seed."""
    on: dict[tuple[str, tuple[str, str, int], int], TrialRow] = {}
    off: dict[tuple[str, tuple[str, str, int], int], TrialRow] = {}
    for r in rows:
        if r.counted:
            (on if r.recovery else off)[(r.site_name, r.config, r.seed)] = r
    return [RecoveryPair(k[0], config_label(k[1]), k[2], off[k], on[k])
            for k in sorted(on.keys() & off.keys())]


def pairs_summary(pairs: Sequence[RecoveryPair]) -> dict[str, int]:
    """Counts: pairs, snag-ended without recovery and saved, collapse-ended and saved."""
    snag = [p for p in pairs if p.snag_ended]
    col = [p for p in pairs if p.collapse_ended]
    return {"pairs": len(pairs), "snag_ended_off": len(snag),
            "snag_saved_on": sum(p.saved for p in snag), "collapse_ended_off": len(col),
            "collapse_saved_on": sum(p.saved for p in col)}


def _outcome(r: TrialRow) -> str:
    if r.status == "completed":
        return f"completed, {r.distance_m:.1f} m"
    kind = (r.failure_kind or r.status).replace("_", " ")
    return f"{kind} at {r.distance_m:.1f} m"


def pairs_markdown(pairs: Sequence[RecoveryPair]) -> str:
    """The summary sentence and one table row per pair."""
    s = pairs_summary(pairs)
    frac = f" ({s['snag_saved_on'] / s['snag_ended_off']:.0%})" if s["snag_ended_off"] else ""
    lines = [
        f"{s['pairs']} pairs. Without recovery {s['snag_ended_off']} ended on a snag or "
        f"needed an operator for one (hub snag, "
        f"stuck wheel, no progress, limb saturation); with recovery **{s['snag_saved_on']} of "
        f"them completed**{frac}. {s['collapse_ended_off']} ended on a collapse; "
        f"{s['collapse_saved_on']} of those completed with recovery.", "",
        "| Site | Configuration | Seed | Recovery OFF | Recovery ON | Recoveries (ON) |",
        "|---|---|---|---|---|---|",
    ]
    for p in pairs:
        mark = " (snag: saved)" if p.snag_ended and p.saved else (
            " (snag)" if p.snag_ended else "")
        lines.append(f"| {p.site} | {p.configuration} | {p.seed} | {_outcome(p.off)}{mark} "
                     f"| {_outcome(p.on)} | {p.on.recoveries} |")
    return "\n".join(lines)
