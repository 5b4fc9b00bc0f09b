"""Are overhang/vertical failures detected? Drive the rover into the paper's terrain features.

Issue 19 item 5, the failure mix: the paper's 38 trials ended 9 times on "a wheel getting
stuck on an overhanging or vertical terrain feature"; our campaigns report none. Either the
monitor does not recognise such a failure (it calls it a hub snag, no progress or nothing),
or the rover never meets one. This script answers the first question directly: it drives the
simulated rover (constant twist, ``server.sim.drive.run_drive``, the mission's
MobilityController and FailureMonitor) head-on and at an angle into

- a vertical step taller than the wheel climbs (``RoverSpec.step_climb_*_m`` + 10 cm),
- an undercut plate whose edge catches the wheel top (``scenarios.undercut_site``),

in both mobility modes, and prints, per case, the first failure the monitor reports (its
kind and the paper class it counts in), whether a hub or fork touched the terrain (truth),
and how far the rover got. With ``--json OUT`` it writes the table.

Usage:
    PYTHONPATH=. python scripts/failure_mix.py [--seconds 40] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from server.autonomy.failure_types import PAPER_CLASS, FailureKind
from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
from server.campaign.provenance import provenance
from server.sim.drive import run_drive
from server.sim.sites.scenarios import step_site, undercut_site


def cases() -> list[tuple[str, Any, str, tuple[float, float, float]]]:
    """(name, site, mode, start (x, y, yaw)) of each drive."""
    out = []
    for mode, climb in (("passive", SPEC.step_climb_passive_m), ("active", SPEC.step_climb_active_m)):
        h = round(climb + 0.10, 3)
        site = step_site(h, size_m=12.0)
        x0 = float(site.stats["step_x_m"]) - 1.8
        for yaw_deg in (0.0, 30.0):
            yaw = math.radians(yaw_deg)
            start = (x0 + 0.3 * (1 - math.cos(yaw)), 6.0 - 1.2 * math.sin(yaw), yaw)
            out.append((f"step {h:.2f} m, {yaw_deg:.0f} deg", site, mode, start))
        u = undercut_site()
        sx, sy, syaw = u.stats["under_side_start"]
        out.append(("undercut plate, clearance 0.18 m", u, mode, (float(sx), float(sy), float(syaw))))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=40.0, help="sim time per drive (s)")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    rows = []
    for name, site, mode, start in cases():
        res = run_drive(site, mode, args.seconds, SPEC.drive_speed_nominal_mps, start=start,
                        seed=0, stop_on_failure=True)
        first = res.failures[0] if res.failures else None
        kind = str(first["kind"]) if first else "none"
        row = {"case": name, "mode": mode, "first_failure": kind,
               "paper_class": PAPER_CLASS[FailureKind(kind)] if first else "-",
               "detail": str(first["detail"]) if first else "", "t_s": first["t_s"] if first else None,
               "distance_m": round(res.distance_m, 3), "hub_touched": res.peak_hub_contact}
        rows.append(row)
        print(f"{name:34s} {mode:8s} -> {kind:15s} ({row['paper_class']}) after "
              f"{res.distance_m:.2f} m, hub touched {res.peak_hub_contact}  {row['detail']}")
    if args.json is not None:
        headline = {"cases": len(rows),
                    "read_as_hub_snag": sum(r["first_failure"] == "hub_snag" for r in rows),
                    "hub_touched": sum(bool(r["hub_touched"]) for r in rows)}
        args.json.write_text(json.dumps({"bench": "failure_mix", "seeds_kind": "tuning",
                                         "headline": headline,
                                         "provenance": provenance("scripts/failure_mix.py"),
                                         "cases": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
