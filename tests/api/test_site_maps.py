"""SiteMaps, the web process's side of the sites: no engine object here, every engine question
goes to the site worker; its typed errors and the map's state come through."""

from __future__ import annotations

from pathlib import Path

import pytest

from server.api.errors import Unavailable
from server.api.goal_list import Goal
from server.api.settings import Settings
from server.api.site_maps import SiteMaps
from server.api.site_worker import MapInfo, SiteInfo, SiteRequest
from server.autonomy.errors import GoalNotTraversable, OutsideMap


class RecordingWorker:
    """Stands in for the site process: records the requests, answers like it."""

    def __init__(self, fail_goals: bool = False, fail_map: bool = False) -> None:
        self.requests: list[SiteRequest] = []
        self.fail_goals, self.fail_map = fail_goals, fail_map

    def ask(self, req: SiteRequest) -> object:
        self.requests.append(req)
        if req.kind == "site":
            return SiteInfo(16.0, (8.0, 8.0, 0.5), ((10.0, 8.0),))
        if req.kind == "map":
            if self.fail_map:
                raise OSError("disk full at /var/cache/europa/maps/site_1")
            return MapInfo(0.05, (320, 320, 80), (0.0, 0.0, -1.0), (16.0, 16.0, 3.0), {})
        if req.kind == "goals" and self.fail_goals:
            raise GoalNotTraversable(f"{req.what} 0 at (3.00, 4.00) m: tipped (roll)")
        return None

    def close(self) -> None:
        pass


def _maps(tmp_path: Path, worker: RecordingWorker) -> SiteMaps:
    settings = Settings(db_path=tmp_path / "r.sqlite3", site_size_m=16.0,
                        _env_file=None)  # type: ignore[call-arg]
    return SiteMaps(settings, worker)  # type: ignore[arg-type]


def test_goal_checks_go_to_the_worker_after_the_map(tmp_path: Path) -> None:
    w = RecordingWorker()
    maps = _maps(tmp_path, w)
    assert maps.state(1) == ("absent", "")
    maps.check_goals(1, [Goal(3.0, 4.0), Goal(5.0, 6.0, 0.25)], modes=1, single_mode="passive")
    assert [r.kind for r in w.requests] == ["map", "goals"]
    req = w.requests[1]
    assert req.goals == ((3.0, 4.0, None), (5.0, 6.0, 0.25)) and req.what == "goal"
    assert (req.modes, req.single_mode, req.key.site_id, req.key.size_m) == (1, "passive", 1,
                                                                             16.0)
    assert maps.state(1) == ("ready", "")
    maps.check_goals(1, [Goal(3.0, 4.0)])
    assert [r.kind for r in w.requests] == ["map", "goals", "goals"]  # the map once


def test_off_site_goals_are_refused_before_the_worker(tmp_path: Path) -> None:
    w = RecordingWorker()
    with pytest.raises(OutsideMap, match=r"goal 1 at \(17.00, 4.00\) m is off site 1"):
        _maps(tmp_path, w).check_goals(1, [Goal(3.0, 4.0), Goal(17.0, 4.0)])
    assert w.requests == []


def test_the_workers_typed_error_comes_through(tmp_path: Path) -> None:
    maps = _maps(tmp_path, RecordingWorker(fail_goals=True))
    with pytest.raises(GoalNotTraversable, match="start 0 at"):
        maps.check_goals(1, [Goal(3.0, 4.0)], what="start")


def test_a_failed_build_is_a_state_with_its_reason_and_no_server_path(tmp_path: Path) -> None:
    maps = _maps(tmp_path, RecordingWorker(fail_map=True))
    with pytest.raises(OSError):
        maps.ensure_map(1)
    state, detail = maps.state(1)
    assert state == "failed" and detail == "OSError: disk full at .../site_1"
    with pytest.raises(Unavailable, match="is failed, not built"):
        maps.elevation(1, 0.5)


def test_site_info_and_start_are_asked_once(tmp_path: Path) -> None:
    w = RecordingWorker()
    maps = _maps(tmp_path, w)
    assert maps.suggested_start(2) == (8.0, 8.0, 0.5)
    assert maps.site_info(2).goals == ((10.0, 8.0),)
    assert [r.kind for r in w.requests] == ["site"] and maps.map_info(2) is None


_WEB_PROCESS = r"""
import sys
from fastapi.testclient import TestClient
from server.api.app import create_app
from server.api.settings import Settings

settings = Settings(db_path=sys.argv[1], site_size_m=16.0, allowed_hosts=["testserver"],
                    _env_file=None)
with TestClient(create_app(settings)) as client:
    r = client.post("/api/v1/sites/1/map", json={})
    assert r.status_code == 200, r.text
    r = client.post("/api/v1/goals", json={"x": 100.0, "y": 4.0})
    assert r.status_code == 422 and r.json()["detail"].startswith("OutsideMap"), r.json()
    start = client.get("/api/v1/sites/1/mission").json()["start"]
    r = client.post("/api/v1/goals", json={"x": start["x"], "y": start["y"]})
    assert r.status_code in (200, 422), r.text
    assert client.get("/api/v1/sites/1/map/elevation").status_code == 200
heavy = sorted(m for m in ("ompl", "numba", "open3d", "trimesh", "pybullet",
                           "server.autonomy.settle", "server.sim.site_map", "server.sim.sites")
               if m in sys.modules)
print("HEAVY", heavy)
"""


def test_the_web_process_builds_no_map_and_no_settler(tmp_path: Path) -> None:
    """Build a map, check goals, read the elevation: the web process loads none of the
    engine's map or settle code (the site worker does)."""
    import os
    import subprocess
    import sys

    for var in ("ROVER_API_TOKEN", "ROVER_HOST", "ROVER_SITE", "ROVER_DB_PATH"):
        os.environ.pop(var, None)
    out = subprocess.run([sys.executable, "-c", _WEB_PROCESS, str(tmp_path / "r.sqlite3")],
                         capture_output=True, text=True, timeout=900, env=dict(os.environ))
    assert out.returncode == 0, out.stderr[-3000:]
    assert "HEAVY []" in out.stdout, out.stdout
