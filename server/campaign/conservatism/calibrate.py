"""Calibrate the planner's rover model on stored conservatism runs, without driving again.

A sample's physics outcome does not depend on the planner's parameters (the simulated start
is set down in the settle's tilt, which no candidate here changes), so a candidate set of
``RoverSpec`` values is judged by re-running only the motion kernel on the stored samples of
``rover bench conservatism`` runs (their ``run.json``) and pairing each new verdict with the
stored outcome. ``rover bench conservatism-calibrate`` runs it.

The rule (docs/conservatism.md, "Calibration", written before any evaluation result was
seen): a candidate's false-reject rate is FR / (TA + FR) pooled over the runs' sites and
both modes; candidates within ``FR_RATE_BOUND`` and at most ``FR_RATE_MAX_RISE`` above the
baseline's rate qualify, and the one with the fewest false accepts is chosen (ties: fewer
false rejects, then the earlier in grid order, which lists each parameter's current value
first). ``BASELINE`` is the code before the calibration (no hub test, the old face and
step numbers; ``RoverSpec``'s ``CALIBRATION_PROVENANCE``). Rows with outcome
"error" are counted apart.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_spec import CALIBRATION_PROVENANCE, DEFAULT_SPEC, RoverSpec
from server.autonomy.seeds import seeds_kind
from server.autonomy.settle import Settler
from server.campaign.conservatism.report import cell_of
from server.campaign.conservatism.sampler import MotionSample
from server.campaign.conservatism.verdict import MODES, mode_checkers, planner_verdict

FR_RATE_BOUND = 0.20
"""Largest pooled false-reject rate FR / (TA + FR) a chosen candidate may have."""
FR_RATE_MAX_RISE = 0.15
"""Largest rise of the false-reject rate over the baseline's a chosen candidate may have."""
BASELINE: dict[str, float] = {k: float(v["before"]) for k, v in CALIBRATION_PROVENANCE.items()}  # type: ignore[arg-type]
"""The planner's parameters before the calibration (no hub test, the old face and step
numbers), written over ``DEFAULT_SPEC``: what every candidate starts from."""
DEFAULT_GRID: dict[str, tuple[float, ...]] = {
    "hub_clearance_m": (-math.inf, 0.0, 0.01, 0.015, 0.02, 0.025, 0.03, 0.035, 0.04, 0.045),
    "face_slope_deg": (35.0, 30.0, 25.0),
    "step_climb_active_m": (0.15, 0.125, 0.10),
}
"""Candidate values per RoverSpec field, the value before the calibration first."""
PURPOSES = ("fit", "validate")
"""``fit`` reads tuning runs only, ``validate`` evaluation runs only (the seed protocol)."""


@dataclass
class StoredRun:
    """One conservatism run as stored: its meta, samples by index and rows."""

    path: str
    meta: dict[str, Any]
    samples: dict[int, MotionSample]
    rows: list[dict[str, Any]]


def load_stored(run_dir: Path) -> StoredRun:
    """The samples and rows of ``run_dir/run.json``.

    Raises:
        InvalidInput: No readable conservatism run.json there.
    """
    path = Path(run_dir) / "run.json"
    try:
        doc = json.loads(path.read_text())
        meta, samples, rows = doc["meta"], doc["samples"], doc["rows"]
    except (OSError, ValueError, KeyError) as exc:
        raise InvalidInput(f"{path} is not a conservatism run.json ({exc}); give the --out folder "
                           "of a `rover bench conservatism` run") from None
    by_index = {int(d["index"]): MotionSample.from_dict(d) for d in samples}
    return StoredRun(str(run_dir), meta, by_index, list(rows))


def parse_value(text: str) -> float:
    """A grid value: a number, or "off" / "-inf" (a test turned off)."""
    t = text.strip().lower()
    if t in ("off", "-inf"):
        return -math.inf
    try:
        return float(t)
    except ValueError:
        raise InvalidInput(f"grid value {text!r} is not a number (or 'off')") from None


def parse_grid(items: Sequence[str]) -> dict[str, tuple[float, ...]]:
    """``["field=v1,v2", ...]`` as a grid; no items: ``DEFAULT_GRID``.

    Raises:
        InvalidInput: An item without "=", or a field that is not a float RoverSpec field.
    """
    if not items:
        return dict(DEFAULT_GRID)
    floats = {f.name for f in dataclasses.fields(RoverSpec) if isinstance(getattr(DEFAULT_SPEC, f.name), float)}
    grid: dict[str, tuple[float, ...]] = {}
    for item in items:
        name, sep, values = item.partition("=")
        if not sep or not values:
            raise InvalidInput(f"--grid {item!r}: give field=value1,value2,... (e.g. hub_clearance_m=off,0.02)")
        if name not in floats:
            raise InvalidInput(f"--grid {name!r} is not a float RoverSpec field; one of {sorted(floats)}")
        grid[name] = tuple(parse_value(v) for v in values.split(","))
    return grid


def candidates(grid: dict[str, tuple[float, ...]]) -> list[dict[str, float]]:
    """Every combination of the grid's values, in grid order (the first value of each first)."""
    names = list(grid)
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*(grid[n] for n in names))]


def spec_of(params: dict[str, float], base: RoverSpec = DEFAULT_SPEC) -> RoverSpec:
    """``base`` with ``BASELINE`` and then ``params`` written in."""
    values: dict[str, Any] = {**BASELINE, **params}
    return dataclasses.replace(base, **values)


def rejudge(runs: Sequence[StoredRun], params: dict[str, float],
            maps: dict[tuple[int, int, float], Any]) -> list[dict[str, Any]]:
    """Every stored row with the verdict of ``params`` (``accepted``, ``reason``) and the stored
    outcome; ``stored_accepted`` keeps the run's own verdict."""
    spec = spec_of(params)
    out: list[dict[str, Any]] = []
    for run in runs:
        key = (int(run.meta["site"]), int(run.meta["site_seed"]), float(run.meta["size_m"]))
        checkers = mode_checkers(Settler(maps[key], spec))
        for row in run.rows:
            new = dict(row, stored_accepted=row.get("accepted"), site=key[0])
            if row.get("outcome") != "error" and row.get("mode") in MODES:
                v = planner_verdict(checkers[str(row["mode"])], run.samples[int(row["index"])])
                new["accepted"], new["reason"] = v.accepted, v.reason
            out.append(new)
    return out


def tally(rows: Sequence[dict[str, Any]], detail: bool = False) -> dict[str, Any]:
    """Confusion counts of re-judged rows: TA, FA, FR, TR, errors, the FR and FA rates, the
    outcomes of the false accepts, per mode (and with ``detail`` per hazard class and mode)."""
    cells = Counter(cell_of(r) or "error" for r in rows)
    t: dict[str, Any] = {k: cells.get(k, 0) for k in ("TA", "FA", "FR", "TR")}
    t["errors"] = cells.get("error", 0)
    t["rows"] = len(rows)
    clean = t["TA"] + t["FR"]
    acc = t["TA"] + t["FA"]
    t["fr_rate"] = round(t["FR"] / clean, 4) if clean else None
    t["fa_rate"] = round(t["FA"] / acc, 4) if acc else None
    t["fa_outcomes"] = dict(sorted(Counter(str(r["outcome"]) for r in rows if cell_of(r) == "FA").items()))
    t["by_mode"] = {m: _cells([r for r in rows if r.get("mode") == m]) for m in MODES}
    if detail:
        keys = sorted({(str(r.get("hazard")), str(r.get("mode"))) for r in rows})
        t["by_hazard_mode"] = {f"{h}/{m}": _cells([r for r in rows if (r.get("hazard"), r.get("mode")) == (h, m)])
                               for h, m in keys}
        t["reasons"] = dict(sorted(Counter(str(r["reason"]) for r in rows if r.get("accepted") is False).items()))
    return t


def _cells(rows: Sequence[dict[str, Any]]) -> dict[str, int]:
    c = Counter(cell_of(r) or "error" for r in rows)
    return {k: c.get(k, 0) for k in ("TA", "FA", "FR", "TR", "error")}


def qualifies(t: dict[str, Any], base: dict[str, Any]) -> bool:
    """The rule's false-reject bound (module docstring)."""
    rate, base_rate = t["fr_rate"] or 0.0, base["fr_rate"] or 0.0
    return rate <= FR_RATE_BOUND + 1e-12 and rate <= base_rate + FR_RATE_MAX_RISE + 1e-12


def choose(tallies: Sequence[dict[str, Any]], base: dict[str, Any]) -> int | None:
    """Index of the chosen candidate (module docstring), None when none qualifies."""
    ok = [i for i, t in enumerate(tallies) if qualifies(t, base)]
    return min(ok, key=lambda i: (tallies[i]["FA"], tallies[i]["FR"], i)) if ok else None


def changes(base_rows: Sequence[dict[str, Any]], rows: Sequence[dict[str, Any]]) -> dict[str, int]:
    """How the cells moved from the baseline's verdicts to a candidate's (e.g. "FA->TR")."""
    moved = Counter(f"{cell_of(a)}->{cell_of(b)}" for a, b in zip(base_rows, rows, strict=True)
                    if cell_of(a) != cell_of(b))
    return dict(sorted(moved.items()))


def jsonable(params: dict[str, float]) -> dict[str, float | str]:
    """Parameters for JSON: a test turned off (-inf) as "off"."""
    return {k: (v if math.isfinite(v) else "off") for k, v in params.items()}


def calibrate(run_dirs: Sequence[Path], grid: dict[str, tuple[float, ...]], purpose: str = "fit",
              maps: dict[tuple[int, int, float], Any] | None = None) -> dict[str, Any]:
    """Re-judge the stored runs with every candidate of ``grid``; the tallies and the choice.

    ``maps`` maps (site, site seed, size) to the TerrainMap of each run (default: the cached
    survey map, ``server.sim.site_map``).

    Raises:
        InvalidInput: No run, an unknown purpose, or runs of the wrong seed kind for it.
    """
    if purpose not in PURPOSES:
        raise InvalidInput(f"purpose must be one of {PURPOSES}, got {purpose!r}")
    runs = [load_stored(Path(d)) for d in run_dirs]
    if not runs:
        raise InvalidInput("give at least one conservatism run folder (--runs DIR ...)")
    kind = seeds_kind([int(r.meta["site_seed"]) for r in runs])
    want = "tuning" if purpose == "fit" else "evaluation"
    if kind != want:
        raise InvalidInput(f"--purpose {purpose} reads {want} runs only (seed protocol); these are {kind}")
    if maps is None:
        from server.sim.site_map import load_or_build_site_map  # the map cache: only here

        maps = {}
        for r in runs:
            key = (int(r.meta["site"]), int(r.meta["site_seed"]), float(r.meta["size_m"]))
            if key not in maps:
                maps[key] = load_or_build_site_map(*key)
    cands = candidates(grid)
    base_rows = rejudge(runs, {}, maps)
    base = tally(base_rows, detail=True)
    stored_mismatch = sum(1 for r in base_rows if r.get("outcome") != "error" and r["accepted"] != r["stored_accepted"])
    results, all_rows = [], []
    for params in cands:
        rows = rejudge(runs, params, maps)
        all_rows.append(rows)
        results.append({"params": jsonable(params), **tally(rows)})
    pick = choose(results, base)
    chosen = None
    if pick is not None:
        chosen = {"index": pick, "params": results[pick]["params"], **tally(all_rows[pick], detail=True),
                  "changes_from_baseline": changes(base_rows, all_rows[pick])}
    return {"purpose": purpose, "seeds_kind": kind, "runs": [_run_meta(r) for r in runs],
            "rule": {"fr_rate": "FR / (TA + FR), pooled", "fr_rate_bound": FR_RATE_BOUND,
                     "fr_rate_max_rise": FR_RATE_MAX_RISE, "objective": "fewest FA",
                     "ties": "fewer FR, then grid order"},
            "baseline": {"params": jsonable(BASELINE), **base,
                         "stored_verdict_mismatches": stored_mismatch},
            "grid": {k: [v if math.isfinite(v) else "off" for v in vals] for k, vals in grid.items()},
            "candidates": results, "chosen": chosen}


def _run_meta(run: StoredRun) -> dict[str, Any]:
    m = run.meta
    return {"path": Path(run.path).name, "site": m.get("site"), "seeds_kind": m.get("seeds_kind"),
            "index": m.get("index"), "site_seed": m.get("site_seed"), "samples": m.get("samples"),
            "rows": len(run.rows), "commit": m.get("commit", ""), "start": m.get("start", "")}
