"""Mission process bodies for the mission-limit tests (module-level: spawned children import
them). They stand in for ``mission_worker.mission_child`` in a real child process."""

from __future__ import annotations

import time
from typing import Any

from server.autonomy.transforms import Pose
from server.childproc import Channel
from server.mission.messages import Telemetry, encode_live

HANG_SEED = 13
"""Missions with this seed hang in ``quick_or_hang``."""


def _sample(t_s: float) -> dict[str, Any]:
    """One live telemetry message, as ``mission_child`` streams it."""
    pose = Pose(1.0 + t_s, 2.0, 0.1)
    return encode_live(Telemetry(
        t_s=t_s, world_from_rover=pose, estimate=pose, tracker_state="drive",
        waypoint_index=0, goal_index=0, mode="active", speed_mps=0.2, distance_m=t_s,
        energy_kj_per_m=0.0, failures=0, recoveries=0, localization_health="ok",
        wheel4_contact_z_m=0.0, wheel4_planned_z_m=None, motor_current_max_a=1.0,
        motor_current_mean_a=0.5))


def hang_forever(channel: Channel, config: dict[str, Any]) -> dict[str, Any]:
    """Sends one telemetry sample, then sleeps for an hour, deaf to Cancel: a hung mission."""
    channel.emit(_sample(0.0))
    time.sleep(3600.0)
    raise AssertionError("a hung mission must have been killed long before this")


def quick_or_hang(channel: Channel, config: dict[str, Any]) -> dict[str, Any]:
    """Hangs when the seed is HANG_SEED, else drives a pretend metre and completes."""
    if config["seed"] == HANG_SEED:
        return hang_forever(channel, config)
    channel.emit(_sample(0.0))
    channel.emit(_sample(1.0))
    return {"status": "completed", "message": "reached every goal",
            "metrics": {"distance_m": 1.0}, "events": [], "plans": [], "track": []}


def obey_cancel(channel: Channel, config: dict[str, Any]) -> dict[str, Any]:
    """Runs until told "cancel", then ends with its own report (a mission that obeys)."""
    channel.emit(_sample(0.0))
    for word in channel.commands():
        if word == "cancel":
            break
    return {"status": "cancelled", "message": "stopped on request",
            "metrics": {"distance_m": 0.5}, "events": [], "plans": [], "track": []}
