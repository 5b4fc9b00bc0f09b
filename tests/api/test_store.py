"""SQLite store: transactional writes, history across a restart, interrupted missions."""

from __future__ import annotations

import math
import os
import sqlite3
import time
from pathlib import Path

import pytest

from server.api.recorder import Recorder
from server.api.store import Store, StoreLocked, json_safe
from server.autonomy.navigator_types import PlanReason
from server.autonomy.path import PlannedPath
from server.autonomy.transforms import Pose
from server.mission.messages import NewPlan, PlanEvent, Telemetry


def test_mission_lifecycle_and_restart(tmp_path: Path) -> None:
    db = tmp_path / "r.sqlite3"
    s = Store(db)
    done = s.create_mission(1, {"goals": [[1.0, 2.0]]})
    s.set_status(done, "running")
    s.finish_mission(done, "completed", "", {"distance_m": 4.5, "failures": 0,
                                             "rmse_wheel_contact_m": math.nan, "note": "x"},
                     [{"kind": "hub_snag", "t_s": 3.0, "x": 1.0, "y": 2.0}],
                     [{"status": "exact", "poses": []}], {"status": "completed"})
    running = s.create_mission(2, {"goals": None})
    s.set_status(running, "running")
    queued = s.create_mission(1, {"goals": None})
    s.close()

    s2 = Store(db)  # a restart
    assert sorted(s2.interrupted_ids) == [running, queued]
    m = s2.get_mission(done)
    assert m is not None and m["status"] == "completed" and m["has_report"]
    assert m["metrics"] == {"distance_m": 4.5, "failures": 0.0, "rmse_wheel_contact_m": None}
    assert [e["kind"] for e in s2.events(done)] == ["created", "running", "hub_snag",
                                                    "completed"]
    r = s2.get_mission(running)
    assert r is not None and r["status"] == "interrupted" and "server stopped" in r["detail"]
    assert [m["id"] for m in s2.list_missions()] == [queued, running, done]
    assert s2.report(done) == {"status": "completed"} and s2.report(running) is None
    assert s2.active_missions() == []


def test_failed_write_leaves_nothing_half_written(tmp_path: Path) -> None:
    s = Store(tmp_path / "r.sqlite3")
    mid = s.create_mission(1, {})
    s.set_status(mid, "running")
    with pytest.raises(ValueError, match="not a final"):
        s.finish_mission(mid, "running", "", {"distance_m": 1.0}, [], [], None)

    class Unserialisable:
        def __repr__(self) -> str:
            raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"):
        # metrics are written first, then the bad event aborts the transaction
        s.finish_mission(mid, "completed", "", {"distance_m": 1.0},
                         [{"kind": "x", "bad": Unserialisable()}], [], None)
    m = s.get_mission(mid)
    assert m is not None and m["status"] == "running" and m["metrics"] == {}
    assert [e["kind"] for e in s.events(mid)] == ["created", "running"]


def test_plans_round_trip(tmp_path: Path) -> None:
    s = Store(tmp_path / "r.sqlite3")
    pid = s.save_plan({"goals": [[1, 2]]}, {"status": "exact", "cost": math.inf})
    row = s.get_plan(pid)
    assert row is not None and row["path"] == {"status": "exact", "cost": None}
    assert s.get_plan(pid + 1) is None


def test_json_safe_replaces_non_finite() -> None:
    import numpy as np

    assert json_safe({"a": [1.0, math.nan, np.float32(2.5)], "b": np.array([np.inf, 1.0])}) \
        == {"a": [1.0, None, 2.5], "b": [None, 1.0]}


def test_running_campaign_is_interrupted_by_a_restart(tmp_path: Path) -> None:
    s = Store(tmp_path / "r.sqlite3")
    a = s.create_campaign({"name": "smoke"}, total=3)
    s.update_campaign(a, "running", out_dir=str(tmp_path / "c1"))
    b = s.create_campaign({"name": "table1"}, total=38)
    s.update_campaign(b, "finished", detail="38 trials")
    s.close()
    s2 = Store(tmp_path / "r.sqlite3")
    ca, cb = s2.get_campaign(a), s2.get_campaign(b)
    assert ca is not None and ca["state"] == "interrupted" and ca["out_dir"].endswith("c1")
    assert cb is not None and cb["state"] == "finished" and cb["finished_s"] is not None
    assert [c["name"] for c in s2.list_campaigns()] == ["table1", "smoke"]


def test_a_second_server_on_the_same_database_is_refused(tmp_path: Path) -> None:
    db = tmp_path / "r.sqlite3"
    s = Store(db)
    mid = s.create_mission(1, {})
    s.set_status(mid, "running")
    with pytest.raises(StoreLocked, match=rf"pid {os.getpid()}.*ROVER_DB_PATH"):
        Store(db)
    assert s.get_mission(mid)["status"] == "running"  # type: ignore[index]  # not interrupted
    s.close()
    s2 = Store(db)  # the first one stopped: the next may start
    assert s2.interrupted_ids == [mid]
    s2.close()


class _FailingBegin:
    """A connection whose BEGIN fails as a locked database does."""

    def __init__(self, conn: sqlite3.Connection) -> None:
        self._conn = conn

    def execute(self, sql: str, *args: object) -> object:
        if sql.startswith("BEGIN"):
            raise sqlite3.OperationalError("database is locked")
        return self._conn.execute(sql, *args)


def test_a_failed_begin_raises_its_own_error(tmp_path: Path) -> None:
    s = Store(tmp_path / "r.sqlite3")
    real = s._conn
    s._conn = _FailingBegin(real)  # type: ignore[assignment]
    with pytest.raises(sqlite3.OperationalError, match="database is locked"):
        s.create_mission(1, {})
    s._conn = real
    assert s.list_missions() == []
    s.close()


def _tel(t: float, x: float, failures: int = 0) -> Telemetry:
    pose = Pose(x, 2.0, 0.3)
    return Telemetry(t_s=t, world_from_rover=pose, estimate=pose, tracker_state="drive",
                     waypoint_index=0, goal_index=0, mode="passive", speed_mps=0.2,
                     distance_m=x - 1.0, energy_kj_per_m=1.5, failures=failures, recoveries=0,
                     localization_health="ok", wheel4_contact_z_m=0.0, wheel4_planned_z_m=None,
                     motor_current_max_a=1.0, motor_current_mean_a=0.5)


def _plan(t: float, x: float) -> NewPlan:
    path = PlannedPath([], "exact", "abitstar", 4.0, 4.0, 0.1, 0.2)
    return NewPlan(event=PlanEvent.of(t, PlanReason.START, 0, x, 2.0), path=path)


def test_live_record_survives_as_a_partial_interrupted_mission(tmp_path: Path) -> None:
    db = tmp_path / "r.sqlite3"
    s = Store(db)
    mid = s.create_mission(1, {})
    s.set_status(mid, "running")
    rec = Recorder(s, flush_s=0.2)
    rec.live(mid, _plan(0.5, 1.0))
    rec.live(mid, _tel(0.5, 1.0))
    rec.live(mid, _tel(1.0, 1.5))
    rec.live(mid, _tel(1.5, 2.0, failures=1))
    time.sleep(0.5)  # the flusher commits on its own (every flush_s / 2)
    assert len(s.track(mid)) == 3
    rec.live(mid, _tel(2.0, 2.5, failures=1))  # never flushed: the server "dies" now
    s.close()

    s2 = Store(db)
    m = s2.get_mission(mid)
    assert m is not None and m["status"] == "interrupted"
    assert "partial record: 3 telemetry samples up to t=1.5 s" in m["detail"]
    assert m["metrics"]["distance_m"] == pytest.approx(1.0)
    assert m["metrics"]["sim_s"] == pytest.approx(1.5) and m["metrics"]["failures"] == 1.0
    assert [p["x"] for p in s2.track(mid)] == [1.0, 1.5, 2.0]
    kinds = [e["kind"] for e in s2.events(mid)]
    assert kinds == ["created", "running", "plan", "disengagement", "interrupted"], kinds
    plan = s2.events(mid)[2]["data"]
    assert plan["reason"] == "start" and plan["replan"] is False and plan["x"] == 1.0
    s2.close()


def test_the_report_replaces_the_live_plans(tmp_path: Path) -> None:
    s = Store(tmp_path / "r.sqlite3")
    mid = s.create_mission(1, {})
    s.append_records([], [], [(mid, 1.0, {"status": "exact", "poses": []})])
    s.finish_mission(mid, "completed", "", {}, [], [{"status": "exact", "poses": [1]},
                                                     {"status": "approximate", "poses": []}],
                     {"status": "completed"})
    n = s._conn.execute("SELECT COUNT(*) FROM plans WHERE mission_id=?", (mid,)).fetchone()[0]
    assert n == 2
    s.close()
