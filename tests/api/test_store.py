"""SQLite store: transactional writes, history across a restart, interrupted missions."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from server.api.store import Store, json_safe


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
