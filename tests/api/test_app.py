"""The app without driving: health, auth, bad input (422 with a reason), landing page, OpenAPI."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from tests.api.conftest import TOKEN

JSON = {"content-type": "application/json"}


def test_health_and_openapi(client: TestClient) -> None:
    h = client.get("/api/v1/health").json()
    assert h["status"] == "ok" and h["rover"] == "idle" and h["auth_required"] is False
    paths = client.get("/openapi.json").json()["paths"]
    for p in ("/api/v1/sites", "/api/v1/sites/{site_id}/map", "/api/v1/sites/{site_id}/map/elevation",
              "/api/v1/plans", "/api/v1/missions", "/api/v1/missions/{mission_id}/cancel",
              "/api/v1/goals", "/api/v1/health"):
        assert p in paths, p
    assert all(p.startswith("/api/v1/") for p in paths)


def test_token_required_for_changes_only(token_client: TestClient) -> None:
    c = token_client
    assert c.get("/api/v1/health").json()["auth_required"] is True
    assert c.get("/api/v1/goals").status_code == 200  # reads stay open
    r = c.delete("/api/v1/goals")
    assert r.status_code == 401 and "Bearer" in r.json()["detail"]
    assert r.headers["www-authenticate"] == "Bearer"
    r = c.delete("/api/v1/goals", headers={"Authorization": "Bearer wrong"})
    assert r.status_code == 401 and "wrong" in r.json()["detail"]
    for method, path in (("post", "/api/v1/plans"), ("post", "/api/v1/missions"),
                         ("post", "/api/v1/sites/1/map"), ("post", "/api/v1/goals"),
                         ("post", "/api/v1/missions/1/cancel"), ("post", "/api/v1/goals/execute")):
        assert getattr(c, method)(path, json={}).status_code == 401, path
    r = c.delete("/api/v1/goals", headers={"Authorization": f"Bearer {TOKEN}"})
    assert r.status_code == 200 and r.json() == {"goals": [], "version": 1}


def test_no_token_configured_means_open(client: TestClient) -> None:
    assert client.delete("/api/v1/goals").status_code == 200


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e400"])
def test_non_finite_numbers_are_422(client: TestClient, literal: str) -> None:
    body = '{"goals": [{"x": ' + literal + ', "y": 1.0}]}'
    r = client.post("/api/v1/plans", content=body, headers=JSON)
    assert r.status_code == 422
    assert "finite" in r.json()["detail"] and "goals.0.x" in r.json()["detail"]
    r = client.get("/api/v1/sites/1/map/elevation", params={"resolution_m": literal.lower()})
    assert r.status_code == 422


def test_bad_requests_say_what_to_fix(client: TestClient) -> None:
    r = client.post("/api/v1/plans", json={"site_id": 9, "goals": [{"x": 1, "y": 1}]})
    assert r.status_code == 422 and "unknown site 9" in r.json()["detail"]
    assert "1 (benign)" in r.json()["detail"]
    r = client.post("/api/v1/missions", json={"site_id": 0})
    assert r.status_code == 422 and "unknown site 0" in r.json()["detail"]
    five = [{"x": 1.0 + i, "y": 1.0} for i in range(5)]  # max_goals is 4 in these tests
    r = client.post("/api/v1/plans", json={"goals": five})
    assert r.status_code == 422 and "at most 4" in r.json()["detail"]
    r = client.put("/api/v1/goals", json=five)
    assert r.status_code == 422 and "at most 4" in r.json()["detail"]
    r = client.post("/api/v1/plans", json={"goals": [{"x": 1, "y": 1}], "plan_time_s": 50.0})
    assert r.status_code == 422 and "[0.2, 10.0]" in r.json()["detail"]
    r = client.post("/api/v1/missions", json={"options": {"plan_time_s": 0.01}})
    assert r.status_code == 422 and "outside the allowed range" in r.json()["detail"]
    r = client.post("/api/v1/plans", json={"goals": []})
    assert r.status_code == 422 and "goals" in r.json()["detail"]
    r = client.post("/api/v1/plans", json={"goals": [{"x": 1, "y": 1}], "planner": "astar"})
    assert r.status_code == 422 and "abitstar" in r.json()["detail"]
    r = client.post("/api/v1/goals/reorder", json={"order": [1, 0]})
    assert r.status_code == 422 and "permutation" in r.json()["detail"]
    r = client.delete("/api/v1/goals/3")
    assert r.status_code == 422 and "no goal at index 3" in r.json()["detail"]
    r = client.get("/api/v1/sites/1/map/elevation", params={"resolution_m": 0.001})
    assert r.status_code == 422 and "use resolution_m >=" in r.json()["detail"]


def test_unknown_things_are_404(client: TestClient) -> None:
    for path in ("/api/v1/missions/42", "/api/v1/missions/42/report", "/api/v1/plans/42",
                 "/api/v1/missions/42/events"):
        r = client.get(path)
        assert r.status_code == 404 and "42" in r.json()["detail"], path
    assert client.post("/api/v1/missions/42/cancel", json={}).status_code == 404


def test_cors_closed_by_default(client: TestClient) -> None:
    r = client.options("/api/v1/health", headers={"Origin": "http://evil.example",
                                                  "Access-Control-Request-Method": "GET"})
    assert "access-control-allow-origin" not in r.headers


def test_landing_page(client: TestClient) -> None:
    r = client.get("/")
    assert r.status_code == 200 and "text/html" in r.headers["content-type"]
    html = r.text
    assert 'href="/docs"' in html and 'id="console-link"' in html and 'id="missions"' in html
    js = client.get("/app.js").text
    assert "/api/v1" in js and "report_url" in js
    assert client.get("/docs").status_code == 200
