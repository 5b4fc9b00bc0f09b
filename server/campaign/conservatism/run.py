"""``run_conservatism``: seeds, site, samples, chunks over a campaign backend, rows.

Seeds follow the protocol (``server.autonomy.seeds``), in the streams of ``seed_streams``:
the site's seed is seed ``index`` of ``bench conservatism/site<N>``, the sampler's seed is
seed ``index`` of ``.../samples`` and sample k's simulator seed is seed k of
``.../<index>/sim``, all of the chosen kind (evaluation for a reported number, tuning for a
calibration fit). The chunks run on the campaign's local process pool or on Ray
(``server.campaign.runner.make_backend``), each in its own child process.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.seeds import SEED_KINDS, SeedKind, protocol_seed, protocol_seeds
from server.campaign.conservatism.evaluate import ConservatismJob, run_job
from server.campaign.conservatism.hazards import HazardMap, hazard_map
from server.campaign.conservatism.sampler import MotionSample, stratified_samples
from server.campaign.conservatism.verdict import MODES
from server.campaign.runner import make_backend
from server.campaign.trials import TrialConfig
from server.sim.site import Site
from server.sim.site_map import load_or_build_site_map
from server.sim.sites import generate_site

CHUNK_WALL_S_PER_RUN = 300.0
"""Wall-clock allowance of one driven run in a chunk (s): a run took 5-10 s at load 3 and
85 s to over 170 s at load 15, where 120 s timed a chunk of 3 samples out (session 7)."""
CHUNK_START_WALL_S = 300.0
"""Wall-clock allowance of a chunk's start: imports, site generation, map load (s)."""


def seed_streams(site_id: int) -> dict[str, str]:
    """The protocol streams of a site's conservatism run."""
    base = f"bench conservatism/site{int(site_id)}"
    return {"site": base, "samples": f"{base}/samples", "sim": f"{base}/sim"}


@dataclass
class ConservatismRun:
    """Everything a report needs: the set-up, the samples and one row per (sample, mode)."""

    site_id: int
    size_m: float
    seeds_kind: str
    index: int
    site_seed: int
    sample_seed: int
    samples: list[MotionSample]
    rows: list[dict[str, Any]]
    hazard_fractions: dict[str, float]
    errors: list[str] = field(default_factory=list)
    site: Site | None = None
    hmap: HazardMap | None = None
    start: str = "settled"

    def meta(self) -> dict[str, Any]:
        return {"site": self.site_id, "size_m": self.size_m, "seeds_kind": self.seeds_kind,
                "index": self.index, "site_seed": self.site_seed, "sample_seed": self.sample_seed,
                "samples": len(self.samples), "rows": len(self.rows), "modes": list(MODES),
                "hazard_fractions": self.hazard_fractions, "errors": self.errors, "start": self.start}


def _chunks(samples: Sequence[MotionSample], sim_seeds: Sequence[int], size: int, site_id: int,
            site_seed: int, size_m: float, settled_start: bool) -> list[ConservatismJob]:
    jobs = []
    for k in range(0, len(samples), size):
        part = samples[k:k + size]
        jobs.append(ConservatismJob(
            trial_id=f"chunk{k // size:04d}",
            wall_timeout_s=CHUNK_START_WALL_S + CHUNK_WALL_S_PER_RUN * len(part) * len(MODES),
            site_id=site_id, site_seed=site_seed, size_m=size_m,
            samples=tuple(s.to_dict() for s in part), sim_seeds=tuple(sim_seeds[k:k + size]),
            settled_start=settled_start))
    return jobs


def _error_rows(job: ConservatismJob, error: str) -> list[dict[str, Any]]:
    """Rows of a chunk that failed: every sample and mode with outcome "error"."""
    rows = []
    for d in job.samples:
        s = MotionSample.from_dict(d)
        for mode in MODES:
            rows.append({"index": s.index, "stratum": s.stratum, "hazard": s.hazard, "mode": mode,
                         "start_x": s.start_xy[0], "start_y": s.start_xy[1], "end_x": s.end_xy[0],
                         "end_y": s.end_xy[1], "accepted": None, "reason": "error", "outcome": "error",
                         "clean": None, "severe": None, "detail": error.splitlines()[-1][:200] if error else ""})
    return rows


def run_conservatism(site_id: int, samples: int, seeds_kind: SeedKind = "evaluation", index: int = 0,
                     size_m: float = 40.0, workers: int = 2, ray_address: str | None = None,
                     chunk: int = 4, progress: Callable[[str], None] | None = None,
                     settled_start: bool = True) -> ConservatismRun:
    """Sample ``samples`` motions on the seeded site and judge each in both modes.

    Raises:
        InvalidInput: A bad seed kind, index, sample count or chunk size.
    """
    if seeds_kind not in SEED_KINDS:
        raise InvalidInput(f"--seeds must be one of {SEED_KINDS}, got {seeds_kind!r}")
    for name, value in (("--samples", samples), ("--chunk", chunk)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise InvalidInput(f"{name} must be an integer >= 1, got {value!r}")
    if isinstance(index, bool) or not isinstance(index, int) or index < 0:
        raise InvalidInput(f"--index must be an integer >= 0, got {index!r}")
    say = progress or (lambda msg: print(msg, file=sys.stderr, flush=True))
    streams = seed_streams(site_id)
    site_seed = protocol_seed(seeds_kind, streams["site"], index)
    sample_seed = protocol_seed(seeds_kind, streams["samples"], index)
    site = generate_site(site_id, site_seed, size_m)
    say(f"site {site_id} seed {site_seed} ({seeds_kind}): map ...")
    load_or_build_site_map(site_id, site_seed, size_m)  # built once here, read by every chunk
    hmap = hazard_map(site, DEFAULT_SPEC)
    chosen = stratified_samples(hmap, DEFAULT_SPEC, samples, sample_seed)
    sim_seeds = protocol_seeds(seeds_kind, f"{streams['sim']}/{index}", len(chosen))
    jobs = _chunks(chosen, sim_seeds, chunk, site_id, site_seed, size_m, settled_start)
    backend = make_backend(workers=workers, ray_address=ray_address)
    rows: list[dict[str, Any]] = []
    errors: list[str] = []
    # The backends read only a trial's trial_id and wall_timeout_s (executor, pool, Ray), so a
    # chunk runs through them as a campaign trial does; the casts say so to the type checker.
    fn = cast(Callable[[TrialConfig], dict[str, Any]], run_job)
    for rec in backend.run(fn, cast(list[TrialConfig], jobs), lambda: None):
        job = cast(ConservatismJob, rec.trial)
        if rec.state == "done" and rec.result is not None:
            rows += rec.result["rows"]
            say(f"{job.trial_id}: {len(job.samples)} samples in {rec.wall_s:.0f} s")
        else:
            errors.append(f"{job.trial_id}: {rec.error}")
            rows += _error_rows(job, rec.error or "")
            say(f"{job.trial_id}: error: {(rec.error or '').splitlines()[-1:]}")
    rows.sort(key=lambda r: (int(r["index"]), MODES.index(str(r["mode"]))))
    return ConservatismRun(site_id, float(size_m), seeds_kind, int(index), site_seed, sample_seed, chosen,
                           rows, hmap.fractions(), errors, site, hmap, "settled" if settled_start else "level")
