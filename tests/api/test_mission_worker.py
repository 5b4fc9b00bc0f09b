"""Missions always end: Cancel kills a hung mission after its grace, the wall-clock limit stops
one that runs too long, and a hung mission never blocks the queue (real child processes)."""

from __future__ import annotations

import signal
import threading
import time
from pathlib import Path
from typing import Any

import pytest

from server.api.mission_manager import MissionManager
from server.api.mission_state import MissionOptionsSpec
from server.api.mission_worker import Killed, MissionRun
from server.api.settings import Settings
from server.api.site_maps import SiteMaps
from server.api.store import Store
from tests.api import mission_targets

GRACE_S = 1.0
SLACK_S = 4.0  # the reader's poll, the kill and the reaping, on a loaded 2-core machine


def test_cancel_kills_a_hung_mission_after_its_grace() -> None:
    run = MissionRun({"seed": 0}, wall_limit_s=600.0, stop_grace_s=GRACE_S,
                     target=mission_targets.hang_forever)
    run.start()
    stream = run.messages()
    assert next(stream)[0] == "live"
    t0 = time.monotonic()
    run.send("cancel")
    rest = list(stream)
    waited = time.monotonic() - t0
    assert rest == [("killed", Killed(
        "cancelled", "cancelled; it did not stop within 1 s and its process was killed"))]
    assert GRACE_S <= waited < GRACE_S + SLACK_S
    assert run.join(5.0) == -signal.SIGKILL


def test_the_wall_clock_limit_ends_a_hung_mission_as_an_error() -> None:
    run = MissionRun({"seed": 0}, wall_limit_s=2.0, stop_grace_s=GRACE_S,
                     target=mission_targets.hang_forever)
    t0 = time.monotonic()
    run.start()
    msgs = list(run.messages())
    took = time.monotonic() - t0
    assert [k for k, _ in msgs] == ["live", "killed"]
    end = msgs[-1][1]
    assert end.status == "error"
    assert end.message == ("the mission passed its wall-clock limit of 2 s "
                           "(ROVER_MISSION_WALL_LIMIT_S); it did not stop within 1 s and its "
                           "process was killed")
    assert 2.0 + GRACE_S <= took < 2.0 + GRACE_S + SLACK_S
    assert run.stop_reason == "wall_limit"
    run.join(5.0)


def test_a_mission_stopped_at_its_limit_keeps_its_own_report() -> None:
    run = MissionRun({"seed": 0}, wall_limit_s=2.0, stop_grace_s=30.0,
                     target=mission_targets.obey_cancel)
    run.start()
    kind, report = list(run.messages())[-1]
    assert kind == "result"
    assert report["status"] == "error" and report["metrics"] == {"distance_m": 0.5}
    assert report["message"] == ("the mission passed its wall-clock limit of 2 s "
                                 "(ROVER_MISSION_WALL_LIMIT_S) and was stopped: stopped on request")
    assert run.join(10.0) == 0


def test_the_wall_clock_stops_while_the_mission_is_paused() -> None:
    run = MissionRun({"seed": 0}, wall_limit_s=3.0, stop_grace_s=30.0,
                     target=mission_targets.obey_cancel)
    run.start()
    run.send("pause")
    msgs: list[tuple[str, Any]] = []
    reader = threading.Thread(target=lambda: msgs.extend(run.messages()), daemon=True)
    reader.start()
    time.sleep(4.0)
    assert run.stop_reason is None and reader.is_alive()  # 4 s paused: still running
    run.send("resume")
    reader.join(3.0 + SLACK_S)
    assert run.stop_reason == "wall_limit" and msgs[-1][1]["status"] == "error"
    run.join(10.0)


def test_bad_limits_are_refused() -> None:
    with pytest.raises(ValueError, match="wall_limit_s must be > 0"):
        MissionRun({}, wall_limit_s=0.0, stop_grace_s=1.0)
    with pytest.raises(ValueError, match="unknown control word 'halt'"):
        MissionRun({}, wall_limit_s=1.0, stop_grace_s=1.0).send("halt")


def _wait_final(store: Store, mid: int, timeout_s: float) -> dict[str, Any]:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        row = store.get_mission(mid)
        assert row is not None
        if row["status"] not in ("queued", "running"):
            return row
        time.sleep(0.05)
    raise AssertionError(f"mission {mid} did not end within {timeout_s} s: {row}")


def test_hung_missions_never_block_the_queue(tmp_path: Path) -> None:
    settings = Settings(db_path=tmp_path / "rover.sqlite3", site_size_m=12.0,
                        mission_stop_timeout_s=GRACE_S, mission_wall_limit_s=5.0,
                        _env_file=None)  # type: ignore[call-arg]
    store = Store(settings.db_path)
    manager = MissionManager(settings, store, SiteMaps(settings),
                             mission_target=mission_targets.quick_or_hang)
    try:
        hang = MissionOptionsSpec(seed=mission_targets.HANG_SEED)
        cancelled = manager.submit(None, hang)
        timed_out = manager.submit(None, hang, enqueue=True)
        quick = manager.submit(None, MissionOptionsSpec(seed=0), enqueue=True)
        end = time.monotonic() + 60.0
        while manager.snapshot().telemetry is None:  # the first one runs (and hangs)
            assert time.monotonic() < end, "the first mission never started"
            time.sleep(0.05)
        t0 = time.monotonic()
        assert manager.cancel(cancelled) == "cancelling"
        row = _wait_final(store, cancelled, GRACE_S + SLACK_S)
        assert time.monotonic() - t0 < GRACE_S + SLACK_S
        assert row["status"] == "cancelled" and "process was killed" in row["detail"]
        row = _wait_final(store, timed_out, 60.0 + 5.0 + GRACE_S + SLACK_S)
        assert row["status"] == "error" and "wall-clock limit of 5 s" in row["detail"]
        row = _wait_final(store, quick, 60.0)
        assert row["status"] == "completed" and row["detail"] == "reached every goal"
        assert manager.wait_idle(10.0)
    finally:
        manager.close()
        store.close()
