"""Campaign endpoints: validation (422 listing the problems), 404, the record in the store."""

from __future__ import annotations

from fastapi.testclient import TestClient


def test_bad_campaign_specs_are_422(client: TestClient) -> None:
    r = client.post("/api/v1/campaigns", json={"spec": {"name": "x", "cells": "nope"}})
    assert r.status_code == 422 and "InvalidCampaignSpec" in r.json()["detail"]
    r = client.post("/api/v1/campaigns", json={"spec": "table2"})
    assert r.status_code == 422
    r = client.post("/api/v1/campaigns", json={"spec": "smoke", "trials_scale": 0.0})
    assert r.status_code == 422 and "trials_scale" in r.json()["detail"]
    assert client.get("/api/v1/campaigns").json() == []


def test_unknown_campaign_is_404(client: TestClient) -> None:
    r = client.get("/api/v1/campaigns/7")
    assert r.status_code == 404 and "no campaign 7" in r.json()["detail"]
    assert client.get("/api/v1/campaigns/7/report").status_code == 404


def test_disabled_campaigns_are_409(settings) -> None:  # type: ignore[no-untyped-def]
    from server.api.app import create_app

    app = create_app(settings.model_copy(update={"campaigns_enabled": False}))
    with TestClient(app) as c:
        r = c.post("/api/v1/campaigns", json={"spec": "smoke"})
        assert r.status_code == 409 and "ROVER_CAMPAIGNS_ENABLED" in r.json()["detail"]
