"""Campaigns: start a batch of trials (paper Table I), follow it, read its report."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request
from fastapi.concurrency import run_in_threadpool

from server.api.campaign_jobs import CampaignJobs
from server.api.deps import AuthDep, StoreDep
from server.api.errors import redact_paths
from server.api.schemas import CampaignCreate, CampaignModel, CampaignReport, ErrorModel

router = APIRouter(prefix="/campaigns", tags=["campaigns"])


def _jobs(request: Request) -> CampaignJobs:
    jobs: CampaignJobs = request.app.state.campaigns
    return jobs


def _model(row: dict[str, Any]) -> CampaignModel:
    url = f"/api/v1/campaigns/{row['id']}/report" if row["state"] == "finished" else None
    return CampaignModel.model_validate({**row, "report_url": url,
                                         "detail": redact_paths(str(row.get("detail", "")))})


@router.post("", response_model=CampaignModel, status_code=202, dependencies=[AuthDep],
             responses={409: {"model": ErrorModel}, 422: {"model": ErrorModel},
                        401: {"model": ErrorModel}})
async def start_campaign(req: CampaignCreate, request: Request) -> CampaignModel:
    """Start a campaign in the background (409 while another runs)."""
    jobs = _jobs(request)
    cid = await run_in_threadpool(jobs.start, req.spec, req.trials_scale, req.workers)
    return _model(jobs.status(cid))


@router.get("", response_model=list[CampaignModel])
def list_campaigns(store: StoreDep) -> list[CampaignModel]:
    return [_model(r) for r in store.list_campaigns()]


@router.get("/{campaign_id}", response_model=CampaignModel,
            responses={404: {"model": ErrorModel}})
def campaign_status(campaign_id: int, request: Request) -> CampaignModel:
    """State and progress (trials done, errors) of a campaign."""
    return _model(_jobs(request).status(campaign_id))


@router.get("/{campaign_id}/report", response_model=CampaignReport,
            responses={404: {"model": ErrorModel}})
def campaign_report(campaign_id: int, request: Request) -> CampaignReport:
    """The campaign's report (Markdown: Table I beside the paper, failures by class)."""
    return CampaignReport.model_validate(_jobs(request).report(campaign_id))
