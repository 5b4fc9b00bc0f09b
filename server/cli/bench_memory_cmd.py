"""``rover bench memory``: resident memory over a long simulated mission (JSON on stdout).

    rover bench memory [--site 1] [--seed 0] [--sim-s 7200] [--sample-s 30]
        [--localizer slam|truth] [--out DIR]

The rover drives a loop of goals (the site's suggested goals, then back to its start,
again and again) until ``--sim-s`` of simulated time, with SLAM and the LiDAR on; the
mission then ends in its sim-time limit ("timeout" is the expected status). The process's
RSS is sampled every ``--sample-s`` of sim time. Reported: the samples, the peak
(``ru_maxrss``, which also catches peaks between samples), the RSS at the 10th minute of sim
and at the end, and the growth between them. Targets: peak <= 1.5 GB, growth <= 10 %.
With ``--out`` the mission writes its MCAP log there, and the bench checks it is complete:
one /telemetry message per telemetry callback the bench saw.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import time
from pathlib import Path
from typing import Any

import psutil
from mcap.reader import make_reader

from server.autonomy.errors import InvalidInput
from server.campaign.provenance import provenance
from server.cli.bench import bench_subparsers
from server.mission import MissionConfig, run_mission

PEAK_TARGET_MB = 1500.0
GROWTH_TARGET_PCT = 10.0
GROWTH_FROM_S = 600.0
"""The growth is measured from this sim time (the 10th minute) to the end."""
LAPS = 200
"""Laps of the goal loop queued (more than any --sim-s reaches)."""


def register(subparsers: argparse._SubParsersAction) -> None:
    p = bench_subparsers(subparsers).add_parser(
        "memory", help="RSS over a long simulated mission (a loop of goals)")
    p.add_argument("--site", type=int, default=1, choices=(1, 2, 3))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--size", type=float, default=40.0, help="site side (m)")
    p.add_argument("--sim-s", type=float, default=7200.0, help="simulated time (s)")
    p.add_argument("--sample-s", type=float, default=30.0, help="RSS sample period (sim s)")
    p.add_argument("--localizer", default="slam", choices=("slam", "truth"))
    p.add_argument("--out", type=Path, default=None,
                   help="write the MCAP log here and check that it is complete")
    p.add_argument("--json", action="store_true", help="(output is always JSON)")
    p.set_defaults(func=_run)


def goal_loop(start_xy: tuple[float, float], goals: list[tuple[float, float]],
              laps: int = LAPS) -> list[tuple[float, float]]:
    """The goals, then the start, ``laps`` times over."""
    lap = [*goals, start_xy]
    return [g for _ in range(laps) for g in lap]


def rss_growth(samples: list[dict[str, float]], from_s: float = GROWTH_FROM_S) -> dict[str, Any]:
    """RSS at ``from_s`` (the first sample at or after it), at the end, and the growth (%)."""
    later = [s for s in samples if s["sim_s"] >= from_s]
    if len(later) < 2:
        return {"rss_at_10min_mb": None, "rss_end_mb": samples[-1]["rss_mb"] if samples else None,
                "growth_pct_10min_to_end": None}
    a, b = later[0]["rss_mb"], later[-1]["rss_mb"]
    return {"rss_at_10min_mb": a, "rss_end_mb": b, "growth_pct_10min_to_end": 100.0 * (b - a) / a}


def _run(args: argparse.Namespace) -> int:
    # the simulated world and site generator (pybullet, open3d, trimesh): only for this
    from server.sim.mission_world import open_sim_world
    from server.sim.sites import generate_site

    if not (args.sim_s > 0 and args.sample_s > 0):
        raise InvalidInput("--sim-s and --sample-s must be > 0 s")
    site = generate_site(args.site, args.seed, args.size)
    if site.mission is None:
        raise InvalidInput(f"site {args.site} seed {args.seed} has no suggested goals to loop")
    goals = goal_loop((float(site.mission.start[0]), float(site.mission.start[1])),
                      [(float(x), float(y)) for x, y in site.mission.goals])
    del site
    proc = psutil.Process()
    load_start = [round(x, 2) for x in os.getloadavg()]
    samples: list[dict[str, float]] = []
    state: dict[str, Any] = {"next": 0.0, "telemetry": 0}
    wall0 = time.perf_counter()

    def on_tele(tele: Any) -> None:
        state["telemetry"] += 1
        if tele.t_s + 1e-9 >= state["next"]:
            state["next"] = float(tele.t_s) + args.sample_s
            samples.append({"sim_s": round(float(tele.t_s), 2),
                            "wall_s": round(time.perf_counter() - wall0, 2),
                            "rss_mb": round(proc.memory_info().rss / 2**20, 1),
                            "goal_index": int(tele.goal_index)})

    cfg = MissionConfig(site_id=args.site, seed=args.seed, size_m=args.size, goals=goals,
                        localizer=args.localizer, max_sim_s=args.sim_s, out_dir=args.out)
    res = run_mission(cfg, open_sim_world, on_telemetry=on_tele)
    samples.append({"sim_s": round(float(res.metrics.get("sim_s", 0.0)), 2),
                    "wall_s": round(time.perf_counter() - wall0, 2),
                    "rss_mb": round(proc.memory_info().rss / 2**20, 1),
                    "goal_index": int(res.metrics.get("goals_reached", 0))})
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    growth = rss_growth(samples)
    out: dict[str, Any] = {
        "bench": "memory", "site": args.site, "seed": args.seed, "localizer": args.localizer,
        "sim_s_target": args.sim_s, "sim_s": res.metrics.get("sim_s"),
        "wall_s": time.perf_counter() - wall0, "status": res.status,
        "message": res.message, "goals_reached": res.metrics.get("goals_reached"),
        "distance_m": res.metrics.get("distance_m"),
        "realtime_factor": res.metrics.get("realtime_factor"),
        "peak_rss_mb": peak, **growth,
        "targets": {"peak_rss_mb": PEAK_TARGET_MB, "growth_pct": GROWTH_TARGET_PCT},
        "peak_ok": peak <= PEAK_TARGET_MB,
        "growth_ok": None if growth["growth_pct_10min_to_end"] is None
        else growth["growth_pct_10min_to_end"] <= GROWTH_TARGET_PCT,
        "telemetry_callbacks": state["telemetry"], "samples": samples,
        "load_start_1_5_15": load_start,  # the provenance block has the load at the end
        "provenance": provenance(getattr(args, "command_line", None)),
    }
    if res.log_path is not None:
        out["log"] = log_counts(Path(res.log_path), state["telemetry"])
    print(json.dumps(out, indent=2, default=str), flush=True)
    return 0


def log_counts(path: Path, telemetry_expected: int) -> dict[str, Any]:
    """Messages per topic in an MCAP log (from its summary) and whether /telemetry holds one
    message per telemetry callback."""
    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    if summary is None or summary.statistics is None:
        return {"path": str(path), "complete": False, "reason": "no summary (log not closed?)"}
    topics = {c.id: c.topic for c in summary.channels.values()}
    counts = {topics[cid]: int(n) for cid, n in summary.statistics.channel_message_counts.items()}
    return {"path": str(path), "bytes": path.stat().st_size, "messages": counts,
            "complete": counts.get("/telemetry", 0) == telemetry_expected}
