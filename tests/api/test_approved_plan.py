"""Execute runs the approved plan: a stored plan's id goes to POST /missions and
/goals/execute; the mission tracks that plan's poses; changed goals or options answer 409
"plan again"; an unknown id 404. Real app, map, planner and simulator on the 12 m site."""

from __future__ import annotations

from fastapi.testclient import TestClient

from tests.api.test_missions import wait_status
from tests.api.test_plans import short_goal

OPTS = {"plan_time_s": 1.0}


def test_the_mission_drives_the_approved_plan_pose_for_pose(client: TestClient) -> None:
    _, goal = short_goal(client)
    assert client.put("/api/v1/goals", json=[goal]).status_code == 200
    plan = client.post("/api/v1/goals/plan", json=OPTS).json()
    assert plan["status"] == "exact" and plan["id"] is not None
    assert client.get("/api/v1/goals/state").json()["plan_id"] == plan["id"]
    r = client.post("/api/v1/goals/execute",
                    json={**OPTS, "localizer": "truth", "plan_id": plan["id"]})
    assert r.status_code == 201, r.text
    assert r.json()["request"]["plan_id"] == plan["id"]
    m = wait_status(client, r.json()["id"], {"completed", "failed", "error"}, 300)
    assert m["status"] == "completed", m["detail"]
    report = client.get(m["report_url"]).json()
    tracked = report["plans"][0]
    assert tracked["poses"] == plan["poses"]  # the first path tracked is the approved one
    assert report["plan_events"][0]["reason"] == "approved"
    assert report["metrics"]["replans"] == 0 and report["n_plans"] == 1
    kinds = [e["kind"] for e in client.get(f"/api/v1/missions/{m['id']}/events").json()]
    assert "plan" in kinds and kinds[-1] == "completed"
    state = client.get("/api/v1/goals/state").json()
    assert [e["reason"] for e in state["plan_events"]] == ["approved"]


def test_changed_goals_or_options_answer_409_plan_again(client: TestClient) -> None:
    start, goal = short_goal(client)
    plan = client.post("/api/v1/plans", json={"goals": [goal], **OPTS}).json()
    pid = plan["id"]
    # Other goals than the plan's.
    other = {"x": goal["x"], "y": round(goal["y"] + 0.5, 3)}
    r = client.post("/api/v1/missions", json={"goals": [other], "options": OPTS, "plan_id": pid})
    assert r.status_code == 409, r.text
    assert "goals changed" in r.json()["detail"] and "Plan again" in r.json()["detail"]
    # Other plan options than the plan's (the default budget is not the plan's 1 s).
    r = client.post("/api/v1/missions", json={"goals": [goal], "plan_id": pid})
    assert r.status_code == 409 and "plan_time_s: 1.0 -> 5.0" in r.json()["detail"]
    # The shared goal list moved on since the console's Plan.
    assert client.put("/api/v1/goals", json=[goal]).status_code == 200
    listed = client.post("/api/v1/goals/plan", json=OPTS).json()
    assert client.put("/api/v1/goals", json=[other]).status_code == 200
    r = client.post("/api/v1/goals/execute", json={**OPTS, "plan_id": listed["id"]})
    assert r.status_code == 409 and "Plan again" in r.json()["detail"]
    # A plan from another start than the rover's.
    away = client.post("/api/v1/plans", json={
        "start": {"x": start["x"] - 0.5, "y": start["y"], "yaw_rad": start["yaw_rad"]},
        "goals": [goal], **OPTS}).json()
    r = client.post("/api/v1/missions", json={"goals": [goal], "options": OPTS,
                                              "plan_id": away["id"]})
    assert r.status_code == 409 and "the rover at" in r.json()["detail"]
    assert client.get("/api/v1/missions").json() == []  # nothing was started


def test_an_unknown_plan_id_is_404_and_a_local_mission_cannot_take_one(client: TestClient) -> None:
    _, goal = short_goal(client)
    r = client.post("/api/v1/missions", json={"goals": [goal], "plan_id": 999})
    assert r.status_code == 404
    assert "no plan 999" in r.json()["detail"] and "POST /api/v1/plans" in r.json()["detail"]
    plan = client.post("/api/v1/plans", json={"goals": [goal], **OPTS}).json()
    r = client.post("/api/v1/missions", json={
        "goals": [goal], "options": {**OPTS, "map_kind": "local"}, "plan_id": plan["id"]})
    assert r.status_code == 422 and "global map only" in r.json()["detail"]
    r = client.post("/api/v1/missions", json={"goals": [goal], "plan_id": 0})
    assert r.status_code == 422  # ids start at 1
