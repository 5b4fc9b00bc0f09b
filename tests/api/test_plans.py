"""Plans through the real app: a PlannedPath with named-field poses; settle failures say why.

Small site (12 m) and a short leg; the map and planner are the real ones.
"""

from __future__ import annotations

import math
import re
import time

from fastapi.testclient import TestClient

LEG_M = 2.0


def short_goal(client: TestClient, leg_m: float = LEG_M) -> tuple[dict[str, float], dict[str, float]]:
    """The site's suggested start, and a goal ``leg_m`` ahead of it."""
    m = client.get("/api/v1/sites/1/mission").json()
    s = m["start"]
    goal = {"x": round(s["x"] + leg_m * math.cos(s["yaw_rad"]), 3),
            "y": round(s["y"] + leg_m * math.sin(s["yaw_rad"]), 3)}
    return s, goal


def test_plan_returns_a_planned_path(client: TestClient) -> None:
    start, goal = short_goal(client)
    r = client.post("/api/v1/plans", json={"start": start, "goals": [goal], "plan_time_s": 1.0,
                                            "stop_at_first": True})
    assert r.status_code == 200, r.text
    path = r.json()
    assert path["status"] == "exact" and path["planner"] == "abitstar"
    assert path["length_m"] >= LEG_M * 0.9 and len(path["poses"]) >= 2
    first, last = path["poses"][0]["pose"], path["poses"][-1]["pose"]
    assert set(first) == {"x", "y", "z", "qw", "qx", "qy", "qz"}
    assert math.hypot(first["x"] - start["x"], first["y"] - start["y"]) < 0.05
    assert math.hypot(last["x"] - goal["x"], last["y"] - goal["y"]) < 0.3
    for p in path["poses"]:
        assert p["mode"] in ("passive", "active") and p["body_z_min_m"] <= p["body_z_max_m"]
        assert len(p["contacts_world"]) == 4
    stored = client.get(f"/api/v1/plans/{path['id']}").json()
    assert stored["poses"] == path["poses"]
    state = client.get("/api/v1/goals/state").json()
    assert state["plan"]["length_m"] == path["length_m"]  # the console sees the same plan


def test_goal_where_the_rover_cannot_settle_says_why(client: TestClient) -> None:
    r = client.post("/api/v1/plans", json={"goals": [{"x": 11.99, "y": 0.01}]})
    assert r.status_code == 422
    detail = r.json()["detail"]
    assert "cannot be settled" in detail and "outside_map" in detail, detail
    assert "nearest reachable point" in detail  # says what to do (the map's lattice graph is held)
    r = client.post("/api/v1/plans", json={"goals": [{"x": 30.0, "y": 3.0}]})
    assert r.status_code == 422 and "off site 1" in r.json()["detail"]


def test_plan_through_the_shared_goal_list(client: TestClient) -> None:
    _, goal = short_goal(client)
    r = client.put("/api/v1/goals", json=[goal])
    assert r.status_code == 200 and r.json()["goals"][0]["x"] == goal["x"]
    before = client.get("/api/v1/goals/state").json()["plan_version"]
    r = client.post("/api/v1/goals/plan", json={"plan_time_s": 1.0})
    assert r.status_code == 200, r.text
    assert r.json()["status"] == "exact"
    state = client.get("/api/v1/goals/state").json()
    assert state["plan_version"] == before + 1 and state["goals"] == [{**goal, "yaw_rad": None}]
    r = client.post("/api/v1/goals", json={"x": 11.99, "y": 0.01})  # cannot settle: refused
    assert r.status_code == 422 and len(client.get("/api/v1/goals").json()["goals"]) == 1


def test_a_goal_inside_a_keep_out_is_refused_with_the_nearest_reachable_point(client: TestClient) -> None:
    start, goal = short_goal(client)
    ko = {"x": goal["x"], "y": goal["y"], "radius_m": 0.5, "z_top_m": 50.0, "kind": "hub_snag"}
    t0 = time.perf_counter()
    r = client.post("/api/v1/plans", json={"start": start, "goals": [goal], "keep_outs": [ko]})
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert "GoalNotTraversable" in detail and "inside the keep-out" in detail, detail
    m = re.search(r"nearest reachable point is \((-?[\d.]+), (-?[\d.]+), yaw", detail)
    assert m is not None, detail
    assert time.perf_counter() - t0 < 60.0  # the first request loads the map and its layers
    t0 = time.perf_counter()
    assert client.post("/api/v1/plans", json={"start": start, "goals": [goal], "keep_outs": [ko]}).status_code == 422
    warm_s = time.perf_counter() - t0
    point = {"x": float(m.group(1)), "y": float(m.group(2))}
    assert math.hypot(point["x"] - goal["x"], point["y"] - goal["y"]) > 0.5
    # The named point is reachable: the same plan to it, around the same keep-out, is exact.
    r = client.post("/api/v1/plans", json={"start": start, "goals": [point], "keep_outs": [ko],
                                            "plan_time_s": 2.0, "stop_at_first": True})
    assert r.status_code == 200 and r.json()["status"] == "exact", r.text
    stored = client.get(f"/api/v1/plans/{r.json()['id']}").json()
    assert stored["status"] == "exact"
    assert warm_s < 5.0  # a warm server answers a bad goal quickly (CPU-starved CI: loose bound)
    bad = {**ko, "radius_m": -1.0}
    assert client.post("/api/v1/plans", json={"goals": [goal], "keep_outs": [bad]}).status_code == 422
