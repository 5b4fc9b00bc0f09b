"""Run a campaign: expand the spec, skip stored trials, run the rest, store each as it ends.

The trial function is a parameter (TrialConfig -> JSON-able dict), so the machinery is
testable without the simulator; the CLI passes ``server.campaign.mission_trial.run_trial``
(the real ``run_mission``). Results go to ``<out>/campaign.sqlite`` (``CampaignStore``), one
row per finished trial, so an interrupted campaign resumes where it stopped.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, TextIO

from server.campaign.executor import TrialFn
from server.campaign.pool_backend import PoolBackend
from server.campaign.progress import ProgressBar, format_duration
from server.campaign.provenance import provenance
from server.campaign.ray_backend import RayBackend
from server.campaign.spec import CampaignSpec
from server.campaign.store import CampaignStore
from server.campaign.trials import TrialConfig, TrialRecord, expand_trials


class Backend(Protocol):
    name: str

    def run(
        self, trial_fn: TrialFn, trials: Sequence[TrialConfig], tick: Callable[[], None]
    ) -> Iterator[TrialRecord]: ...


@dataclass
class RunSummary:
    """What one ``run_campaign`` call did.

    Attributes:
        total: Trials in the campaign.
        skipped: Trials already stored (not rerun).
        ran: Trials run in this call.
        errors: Of those, how many ended as errors.
        wall_s: Wall-clock time of this call (s).
        records: The records produced in this call, in completion order.
    """

    total: int
    skipped: int
    ran: int
    errors: int
    wall_s: float
    records: list[TrialRecord] = field(default_factory=list)


def make_backend(
    workers: int = 2, ray_address: str | None = None, start_method: str = "spawn"
) -> Backend:
    """The local pool, or Ray when ``ray_address`` is given (Ray imported lazily)."""
    if ray_address:
        return RayBackend(ray_address, start_method=start_method, max_in_flight=None)
    return PoolBackend(workers=workers, start_method=start_method)


def expected_cost(trial: TrialConfig) -> float:
    """Relative expected run time of a trial, for scheduling (not a prediction in seconds).

    A multi-goal trial drives ~2x as far as a single-goal one; a local-only trial re-plans
    as its map grows; rough sites (2, 3) take longer per metre than the benign site 1.
    """
    goals = len(trial.goals) if trial.goals is not None else (2 if trial.goal_count == "multi" else 1)
    cost = float(goals)
    if trial.map_kind == "local":
        cost *= 1.5
    if trial.site_id != 1:
        cost *= 1.25
    return cost


def longest_first(trials: list[TrialConfig]) -> list[TrialConfig]:
    """Trials by decreasing ``expected_cost``, ties in spec order (stable).

    Starting the long trials first shortens the campaign's wall time on a fixed pool: the
    last trials to finish are short ones, so no worker sits idle while another drives a
    long multi-goal mission alone. Results do not depend on the order (each trial is
    independent and seeded).
    """
    return sorted(trials, key=lambda t: -expected_cost(t))


def run_campaign(
    spec: CampaignSpec,
    out_dir: str | Path,
    trial_fn: TrialFn,
    backend: Backend | None = None,
    retry_errors: bool = False,
    progress: bool = True,
    stream: TextIO | None = None,
    command: str | None = None,
) -> RunSummary:
    """Run every trial of ``spec`` not yet stored in ``out_dir``.

    Args:
        spec: The campaign (already scaled, if wanted).
        out_dir: Output folder; created; holds campaign.sqlite.
        trial_fn: Module-level function TrialConfig -> dict (picklable by reference).
        backend: PoolBackend (default, 2 workers) or RayBackend.
        retry_errors: Also rerun trials stored as errors (finished results are always kept).
        progress: Draw the progress bar on ``stream`` (stderr by default).
        command: The command line, stored with the run's provenance (commit, date, load).

    Returns:
        A RunSummary. Raises CampaignStoreMismatch if out_dir holds a different campaign.
    """
    t0 = time.monotonic()
    backend = backend if backend is not None else make_backend()
    trials = expand_trials(spec)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with CampaignStore(out) as store:
        store.check_compatible(trials)
        store.put_meta("spec", spec.model_dump(mode="json"))
        finished = store.finished_ids(include_errors=not retry_errors)
        todo = longest_first([t for t in trials if t.trial_id not in finished])
        bar = ProgressBar(
            total=len(trials),
            already_done=len(trials) - len(todo),
            label=f"{spec.name} ({backend.name})",
            stream=stream if stream is not None else sys.stderr,
            enabled=progress,
        )
        summary = RunSummary(total=len(trials), skipped=len(trials) - len(todo), ran=0,
                             errors=0, wall_s=0.0)
        try:
            for rec in backend.run(trial_fn, todo, bar.tick):
                store.record(rec)
                summary.records.append(rec)
                summary.ran += 1
                summary.errors += rec.state == "error"
                bar.update(rec)
        finally:
            bar.close()
            summary.wall_s = time.monotonic() - t0
            store.put_meta(
                "last_run",
                {
                    "backend": backend.name,
                    "ran": summary.ran,
                    "skipped": summary.skipped,
                    "errors": summary.errors,
                    "wall_s": summary.wall_s,
                    "wall": format_duration(summary.wall_s),
                    "provenance": provenance(command),
                },
            )
    return summary
