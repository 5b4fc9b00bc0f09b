import threading
import time

import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.transforms import Pose
from server.mission import MissionConfig, MissionControl, MissionResult, Telemetry


def test_config_validation_names_the_bad_field() -> None:
    MissionConfig(site_id=1, goals=[(5.0, 5.0)]).validate()
    with pytest.raises(InvalidInput, match="modes"):
        MissionConfig(site_id=1, modes=3).validate()
    with pytest.raises(InvalidInput, match="map_kind"):
        MissionConfig(site_id=1, map_kind="both").validate()
    with pytest.raises(InvalidInput, match="single_mode"):
        MissionConfig(site_id=1, modes=1, single_mode="locked").validate()
    assert MissionConfig(site_id=1).single_mode == "active"  # the paper's single mode
    with pytest.raises(InvalidInput, match="localizer"):
        MissionConfig(site_id=1, localizer="gps").validate()
    with pytest.raises(InvalidInput, match="outside"):
        MissionConfig(site_id=1, size_m=20.0, goals=[(25.0, 1.0)]).validate()
    with pytest.raises(InvalidInput, match="empty"):
        MissionConfig(site_id=1, goals=[]).validate()
    with pytest.raises(InvalidInput, match="plan_budget"):
        MissionConfig(site_id=1, plan_budget="seconds").validate()


def test_control_pause_resume_cancel_across_threads() -> None:
    c = MissionControl()
    assert not c.paused and not c.cancelled
    c.pause()
    assert c.paused
    t0 = time.monotonic()
    c.wait_while_paused(0.05)
    assert time.monotonic() - t0 >= 0.04
    threading.Thread(target=c.cancel).start()
    c.wait_while_paused(5.0)
    assert c.cancelled and not c.paused


def test_result_json_flattens_metrics() -> None:
    r = MissionResult(status="completed", metrics={"distance_m": 3.5, "failures": 0},
                      config=MissionConfig(site_id=2))
    d = r.to_dict()
    assert d["status"] == "completed" and d["distance_m"] == 3.5 and d["config"]["site_id"] == 2
    t = Telemetry(1.0, Pose(0, 0, 0), Pose(0, 0, 0), "drive", 2, 0, "passive", 0.1, 1.0, 20.0,
                  0, 0, "ok", 0.1, 0.12, 3.0, 1.0)
    assert t.to_dict()["estimate"]["qw"] == 1.0
    assert t.to_dict()["keep_outs"] == []
    t.keep_outs = [{"x": 1.0, "y": 2.0, "radius_m": 0.3, "z_top_m": 0.4, "kind": "hub_snag"}]
    assert t.to_dict()["keep_outs"][0]["radius_m"] == 0.3
