"""Campaigns started through the API: one at a time, in a background thread.

A campaign (``server.campaign``) runs many independent simulated missions in its own worker
processes and stores every finished trial in ``<out>/campaign.sqlite``; here we keep the
job's record (spec, folder, state) in the server's Store and read progress from the
campaign's own store. Folders live under ``settings.campaigns_dir/<id>``.
"""

from __future__ import annotations

import logging
import threading
from pathlib import Path
from typing import Any

from server.api.errors import Conflict, NotFound
from server.api.settings import Settings
from server.api.store import Store
from server.campaign.mission_trial import run_trial
from server.campaign.report import write_report
from server.campaign.runner import make_backend, run_campaign
from server.campaign.spec import parse_spec
from server.campaign.spec_loader import load_spec
from server.campaign.store import CampaignStore
from server.campaign.trials import expand_trials

log = logging.getLogger(__name__)


class CampaignJobs:
    """Start, follow and report campaigns.

    Args:
        settings: Server settings (campaigns_dir, campaign_workers).
        store: The server's Store (campaign records).
    """

    def __init__(self, settings: Settings, store: Store) -> None:
        self.settings = settings
        self.store = store
        self._lock = threading.Lock()
        self._running: int | None = None

    def start(self, spec: str | dict[str, Any], trials_scale: float, workers: int) -> int:
        """Validate ``spec`` (built-in name or a spec object), then run it in the background.

        Raises:
            InvalidCampaignSpec (422): the spec is not valid (every problem listed).
            Conflict (409): a campaign is already running.
        """
        if not self.settings.campaigns_enabled:
            raise Conflict("campaigns are disabled on this server; start it with "
                           "ROVER_CAMPAIGNS_ENABLED=true, or run `rover campaign run`")
        parsed = load_spec(spec) if isinstance(spec, str) else parse_spec(spec, "request body")
        parsed = parsed.scaled(trials_scale)
        total = len(expand_trials(parsed))
        with self._lock:
            if self._running is not None:
                raise Conflict(f"campaign {self._running} is running; wait for it to finish "
                               f"(GET /api/v1/campaigns/{self._running})")
            cid = self.store.create_campaign(parsed.model_dump(mode="json"), total)
            out = self.settings.campaigns_dir / str(cid)
            self.store.update_campaign(cid, "running", out_dir=str(out))
            self._running = cid
        threading.Thread(target=self._run, args=(cid, parsed, out, workers),
                         name=f"campaign-{cid}", daemon=True).start()
        return cid

    def _run(self, cid: int, spec: Any, out: Path, workers: int) -> None:
        try:
            summary = run_campaign(spec, out, run_trial, backend=make_backend(workers=workers),
                                   progress=False)
            write_report(out)
            self.store.update_campaign(
                cid, "finished", detail=f"{summary.ran} trials run, {summary.errors} errors, "
                f"{summary.wall_s:.0f} s")
        except Exception as exc:  # a campaign never takes the server down
            log.exception("campaign %d failed", cid)
            self.store.update_campaign(cid, "failed", detail=f"{type(exc).__name__}: {exc}")
        finally:
            with self._lock:
                self._running = None

    def status(self, cid: int) -> dict[str, Any]:
        """The record plus progress: trials done and errors so far (from the campaign store)."""
        row = self.store.get_campaign(cid)
        if row is None:
            raise NotFound(f"no campaign {cid}; GET /api/v1/campaigns lists them")
        done, errors = 0, 0
        out = Path(row["out_dir"]) if row["out_dir"] else None
        if out is not None and (out / "campaign.sqlite").is_file():
            with CampaignStore(out) as cs:
                recs = cs.records()
            done = len(recs)
            errors = sum(1 for r in recs if r.state == "error")
        row.update(done=done, errors=errors)
        return row

    def report(self, cid: int) -> dict[str, Any]:
        """The report of a finished campaign: its Markdown and the files written beside it."""
        row = self.status(cid)
        out = Path(row["out_dir"]) if row["out_dir"] else None
        md = None if out is None else out / "report.md"
        if md is None or not md.is_file():
            raise NotFound(f"campaign {cid} has no report yet (state {row['state']}); it is "
                           "written when the campaign finishes")
        assert out is not None
        files = sorted(str(p.relative_to(out)) for p in out.rglob("*")
                       if p.is_file() and p.suffix in (".md", ".csv", ".json", ".png"))
        return {"id": cid, "state": row["state"], "markdown": md.read_text(), "files": files}
