"""Issue 21 on campaign results: learn the mode costs from stored trials, and compare.

``runs_from_store`` reads the traces (truth track, eq. 2 energy so far, mode driven) of a
campaign folder's finished trials (``campaign.sqlite``; ``mission_trial`` keeps each trace
downsampled to ``TRACE_SAMPLES`` samples, which keeps the energy sums exact: the energy is
cumulative). ``learn_from_campaigns`` cuts them into driven segments on each trial's own
site map (``load_or_build_site_map``: the map the planner used) and learns the model
(``server.autonomy.energy_model``), refusing evaluation-seed trials (a model learned on
them would be tuned on what it is judged on). ``compare`` tabulates a comparison campaign
(``modecost``): energy per metre (eq. 2) and completion per site and configuration.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from server.autonomy.energy_model import (
    LearnConfig,
    ModeCostModel,
    RunTrace,
    Segments,
    learn_mode_costs,
    run_segments,
)
from server.autonomy.energy_model.terrain_features import terrain_feature_grid
from server.autonomy.errors import InvalidInput, ModeCostModelError
from server.autonomy.seeds import seed_kind
from server.campaign.provenance import provenance
from server.campaign.store import DB_NAME, CampaignStore
from server.campaign.trials import TrialRecord

CONFIGS = ("one-mode", "two-mode fixed", "two-mode learned")
"""The compared configurations, in table order."""


def _records(folder: Path) -> list[TrialRecord]:
    db = Path(folder) / DB_NAME
    if not db.is_file():
        raise InvalidInput(f"{folder} holds no {DB_NAME}: give a folder written by "
                           "`rover campaign run`")
    with CampaignStore(db) as store:
        return store.records()


def runs_from_store(folder: Path) -> list[tuple[RunTrace, float]]:
    """(trace, site size in m) of each finished trial with a trace that records energy."""
    out: list[tuple[RunTrace, float]] = []
    for rec in _records(folder):
        tr = ((rec.result or {}).get("figure") or {}).get("trace") or {}
        if rec.state != "done" or "energy_j" not in tr or "mode" not in tr:
            continue
        t = rec.trial
        out.append((RunTrace(
            run_id=f"{Path(folder).name}:{t.trial_id}", seed=t.seed, site_id=t.site_id,
            commit=str(((rec.result or {}).get("provenance") or {}).get("commit", "unknown")),
            t_s=np.asarray(tr["t_s"], float), xyz=np.asarray(tr["truth_xyz"], float).reshape(-1, 3),
            yaw=np.asarray(tr["truth_yaw"], float), energy_j=np.asarray(tr["energy_j"], float),
            mode=np.asarray(tr["mode"], int)), float(t.size_m)))
    return out


def segments_of(runs: Sequence[tuple[RunTrace, float]], features: Any = None) -> Segments:
    """The driven segments of the runs, each on its site map's feature grid."""
    from server.sim.site_map import load_or_build_site_map  # open3d, trimesh: learning only

    grids: dict[tuple[int, int, float], Any] = {}
    parts = []
    for trace, size in runs:
        key = (trace.site_id, trace.seed, size)
        if key not in grids:
            grids[key] = terrain_feature_grid(load_or_build_site_map(*key), features)
        parts.append(run_segments(trace, grids[key]))
    return Segments.concat(parts)


def learn_from_campaigns(folders: Sequence[Path], command: str,
                         config: LearnConfig | None = None) -> ModeCostModel:
    """The mode-cost model of the campaign folders' trials (tuning seeds only).

    Raises:
        InvalidInput: a folder without a campaign store.
        ModeCostModelError: no trial with an energy trace, an evaluation-seed trial, or too
            little driving in a mode.
    """
    runs = [r for f in folders for r in runs_from_store(Path(f))]
    if not runs:
        raise ModeCostModelError(
            f"no finished trial with an energy trace in {[str(f) for f in folders]}: run "
            "`rover campaign run modecost-train --out <folder>` (this code records energy per tick)")
    evals = [t.run_id for t, _ in runs if seed_kind(t.seed) == "evaluation"]
    if evals:
        raise ModeCostModelError(
            f"{len(evals)} trials ran on evaluation seeds (e.g. {evals[0]}): learn on tuning "
            "seeds only (the modecost-train campaign), and evaluate on evaluation seeds")
    seg = segments_of(runs)
    prov = provenance(command)
    prov["runs"] = [{"run": t.run_id, "seed": t.seed, "site_id": t.site_id, "commit": t.commit}
                    for t, _ in runs]
    prov["energy_model_commits"] = sorted({t.commit for t, _ in runs})
    prov["energy_model_note"] = ("energy per tick as computed by eq. (2) (server.autonomy.energy) "
                                 "at energy_model_commits; re-learn after a RoverSpec motor or "
                                 "current calibration")
    return learn_mode_costs(seg, config=config, provenance=prov)


def _config_of(rec: TrialRecord) -> str | None:
    t = rec.trial
    if t.modes == 1 and t.single_mode == "active" and t.mode_cost == "fixed":
        return CONFIGS[0]
    if t.modes == 2:
        return CONFIGS[1] if t.mode_cost == "fixed" else CONFIGS[2]
    return None


def compare(folder: Path, *more: Path) -> dict[str, Any]:
    """Energy per metre and completion per (site, configuration) of a comparison campaign
    (its trials may be spread over several folders: ``more``; a trial id stored twice is an
    error).

    Per cell: trials, completed, distance, eq. (2) energy per metre over the cell (sum of
    energy over sum of distance) and the median of the trials' own kJ/m; per site, each
    two-mode configuration against one-mode on the seeds both drove (paired ratios).
    Errors (a trial process that died) count as not completed and drive nothing.
    """
    rows: dict[tuple[int, str], list[TrialRecord]] = {}
    records = [r for f in (folder, *more) for r in _records(Path(f))]
    ids = [r.trial.trial_id for r in records]
    if len(set(ids)) != len(ids):
        raise InvalidInput(f"trials stored in more than one of {[str(f) for f in (folder, *more)]}: "
                           "give each folder once, with disjoint cells")
    for rec in records:
        cfg = _config_of(rec)
        if cfg is not None:
            rows.setdefault((rec.trial.site_id, cfg), []).append(rec)
    if not rows:
        raise InvalidInput(f"{folder} holds no one-mode or two-mode trial to compare")
    cells: list[dict[str, Any]] = []
    for (site, cfg), recs in sorted(rows.items(), key=lambda kv: (kv[0][0], CONFIGS.index(kv[0][1]))):
        res = [r.result or {} for r in recs if r.state == "done"]
        d = sum(float(r.get("distance_m") or 0.0) for r in res)
        e = sum(float(r.get("energy_j") or 0.0) for r in res)
        per = [float(r["energy_kj_per_m"]) for r in res
               if r.get("energy_kj_per_m") is not None and float(r.get("distance_m") or 0) >= 1.0]
        cells.append({"site_id": site, "config": cfg, "trials": len(recs),
                      "errors": sum(r.state != "done" for r in recs),
                      "completed": sum(r.get("status") == "completed" for r in res),
                      "distance_m": round(d, 2),
                      "energy_kj_per_m": round(e / 1000.0 / d, 3) if d > 0 else None,
                      "median_trial_kj_per_m": round(float(np.median(per)), 3) if per else None,
                      "by_seed": {str(r.trial.seed): _trial_row(r) for r in recs}})
    return {"cells": cells, "paired": _paired(cells), "provenance": provenance("rover energy compare")}


def _trial_row(rec: TrialRecord) -> dict[str, Any]:
    r = rec.result or {}
    return {"status": r.get("status", rec.state), "distance_m": r.get("distance_m"),
            "energy_j": r.get("energy_j"), "energy_kj_per_m": r.get("energy_kj_per_m")}


def _paired(cells: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per site and two-mode configuration: its kJ/m over one-mode's on the shared seeds
    where both drove at least 1 m (sum over sum, and the per-seed ratios)."""
    out = []
    for c in cells:
        if c["config"] == CONFIGS[0]:
            continue
        base = next((b for b in cells if b["site_id"] == c["site_id"] and b["config"] == CONFIGS[0]), None)
        if base is None:
            continue
        ratios, e2, d2, e1, d1 = [], 0.0, 0.0, 0.0, 0.0
        for seed, row in c["by_seed"].items():
            b = base["by_seed"].get(seed)
            if b is None or not (row.get("distance_m") or 0) >= 1.0 or not (b.get("distance_m") or 0) >= 1.0:
                continue
            ratios.append(row["energy_kj_per_m"] / b["energy_kj_per_m"])
            e2, d2 = e2 + row["energy_j"], d2 + row["distance_m"]
            e1, d1 = e1 + b["energy_j"], d1 + b["distance_m"]
        out.append({"site_id": c["site_id"], "config": c["config"], "seeds": len(ratios),
                    "ratio_to_one_mode": round((e2 / d2) / (e1 / d1), 3) if ratios else None,
                    "per_seed_ratios": [round(r, 3) for r in ratios]})
    return out


def compare_markdown(table: dict[str, Any]) -> str:
    """The comparison as a Markdown table."""
    lines = ["| site | configuration | trials | completed | distance (m) | kJ/m (sum/sum) | "
             "median trial kJ/m |", "|---|---|---|---|---|---|---|"]
    for c in table["cells"]:
        kj = "n/a" if c["energy_kj_per_m"] is None else f"{c['energy_kj_per_m']:.2f}"
        med = "n/a" if c["median_trial_kj_per_m"] is None else f"{c['median_trial_kj_per_m']:.2f}"
        lines.append(f"| {c['site_id']} | {c['config']} | {c['trials']} | {c['completed']} | "
                     f"{c['distance_m']:.1f} | {kj} | {med} |")
    lines += ["", "| site | configuration | paired seeds | kJ/m over one-mode | per seed |",
              "|---|---|---|---|---|"]
    for p in table["paired"]:
        r = "n/a" if p["ratio_to_one_mode"] is None or math.isnan(p["ratio_to_one_mode"]) \
            else f"{p['ratio_to_one_mode']:.3f}"
        lines.append(f"| {p['site_id']} | {p['config']} | {p['seeds']} | {r} | "
                     f"{', '.join(f'{x:.2f}' for x in p['per_seed_ratios'])} |")
    return "\n".join(lines) + "\n"
