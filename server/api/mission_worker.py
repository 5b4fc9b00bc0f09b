"""One mission in its own process: the simulator and planner run there, the server stays up.

The mission process is a :class:`server.childproc.Child`. The parent (:class:`MissionRun`)
sends control words ("cancel", "pause", "resume") as Commands; the child streams Telemetry
and NewPlan messages as Events (``encode_live``) and ends with one Result (the report) or a Failure (the error's type and
message; its traceback goes to the log). A crash of pybullet/ompl in the child ends only the
child; the parent sees it end without a result and records an ``error``.

Every mission ends: one told to stop (Cancel, its wall-clock limit, the server's shutdown) is
killed if it has not ended ``stop_grace_s`` later, so a hung child never blocks the queue.

This module is imported by the web process and by the spawned child: it stays light at import
time (the simulator loads in the child only).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from server.api.store import json_safe
from server.autonomy.errors import InvalidInput
from server.autonomy.path import PlannedPath
from server.childproc import Channel, Child, ChildCrashed, ChildError, Event
from server.mission import MissionConfig, MissionControl, run_mission
from server.mission.messages import LiveMessage, decode_live, encode_live

log = logging.getLogger(__name__)
CONTROL_WORDS = ("cancel", "pause", "resume")


def _report(result: Any) -> dict[str, Any]:
    """The stored report of a MissionResult: its JSON plus every plan and the track."""
    report = dict(result.to_dict())
    report["metrics"] = dict(result.metrics)
    report["plans"] = [p.to_dict() for p in result.plans]
    report["track"] = [p.to_dict() for p in result.track]
    return dict(json_safe(report))


MissionTarget = Callable[[Channel, dict[str, Any]], dict[str, Any]]
"""A mission process body: ``target(channel, config) -> report`` (module-level, picklable)."""
_POLL_S = 0.25  # how often the reader looks at the deadlines while the child is silent


def mission_child(channel: Channel, config: dict[str, Any]) -> dict[str, Any]:
    """Body of the mission process: run the mission, stream telemetry, return the report."""
    # pybullet (the simulated world) loads in the mission process only, never in the web one
    from server.sim.mission_world import open_sim_world

    control = MissionControl()

    def listen() -> None:
        for word in channel.commands():
            if word == "cancel":
                control.cancel()
            elif word == "pause":
                control.pause()
            elif word == "resume":
                control.resume()
        control.cancel()  # told to stop, or the parent is gone: stop the rover

    threading.Thread(target=listen, name="mission-control", daemon=True).start()
    approved = config.get("approved_plan")
    cfg = MissionConfig(**{k: v for k, v in config.items() if k not in ("out_dir", "approved_plan")})
    if config.get("out_dir"):
        cfg.out_dir = Path(config["out_dir"])
    if config.get("goals") is not None:
        cfg.goals = [(float(g[0]), float(g[1])) for g in config["goals"]]
    def emit(msg: LiveMessage) -> None:
        channel.emit(json_safe(encode_live(msg)))

    result = run_mission(cfg, open_sim_world, control, on_telemetry=emit, on_plan=emit,
                         approved_plan=None if approved is None else PlannedPath.from_dict(approved))
    return _report(result)


@dataclass(frozen=True)
class Killed:
    """The outcome of a mission process killed after its stop grace: status and why."""

    status: str
    message: str


class MissionRun:
    """Parent-side handle of one mission process; the mission always ends.

    Args:
        config: MissionConfig fields as a dict (``MissionConfig.to_dict`` format).
        wall_limit_s: Wall-clock seconds the mission may run, pauses excluded; past them it is
            told to stop and ends as an ``error``.
        stop_grace_s: Seconds a mission told to stop may take to end before it is killed.
        target: The process body (``mission_child``; tests pass their own).
    """

    def __init__(self, config: dict[str, Any], wall_limit_s: float, stop_grace_s: float,
                 target: MissionTarget = mission_child) -> None:
        if not wall_limit_s > 0.0 or not stop_grace_s >= 0.0:
            raise ValueError(f"wall_limit_s must be > 0 and stop_grace_s >= 0, got "
                             f"{wall_limit_s} and {stop_grace_s}")
        self._child = Child(target, (config,), name="mission", grace_s=stop_grace_s)
        self.wall_limit_s = wall_limit_s
        self.stop_grace_s = stop_grace_s
        self._lock = threading.Lock()
        self._deadline = float("inf")  # end of the wall-clock limit (monotonic s)
        self._paused_at: float | None = None
        self._stop_at: float | None = None  # when the stop grace runs out
        self.stop_reason: str | None = None
        """Why the mission was told to stop: "cancel", "wall_limit" or "shutdown"."""

    def start(self) -> None:
        self._deadline = time.monotonic() + self.wall_limit_s
        self._child.start()

    def send(self, word: str) -> None:
        """Send a control word ("cancel", "pause", "resume"); ignored once the child ended.

        "cancel" is :meth:`stop` with reason "cancel"; the wall clock stops while paused.
        """
        if word not in CONTROL_WORDS:
            raise ValueError(f"unknown control word {word!r}; use one of {CONTROL_WORDS}")
        if word == "cancel":
            self.stop("cancel")
            return
        with self._lock:
            now = time.monotonic()
            if word == "pause" and self._paused_at is None:
                self._paused_at = now
            elif word == "resume" and self._paused_at is not None:
                self._deadline += now - self._paused_at
                self._paused_at = None
        self._child.send(word)

    def stop(self, reason: str) -> None:
        """Tell the mission to stop (it is killed ``stop_grace_s`` later if still running).

        Args:
            reason: "cancel" (the operator), "wall_limit" or "shutdown"; the first one counts.
        """
        with self._lock:
            if self._stop_at is None:
                self._stop_at = time.monotonic() + self.stop_grace_s
                self.stop_reason = reason
        self._child.send("cancel")

    def _check_deadlines(self) -> Killed | None:
        now = time.monotonic()
        with self._lock:
            paused = self._paused_at is not None
            over = not paused and now >= self._deadline and self._stop_at is None
        if over:
            self.stop("wall_limit")
        with self._lock:
            if self._stop_at is None or now < self._stop_at:
                return None
        self._child.kill()
        return Killed(*self._killed_outcome())

    def _killed_outcome(self) -> tuple[str, str]:
        tail = (f"it did not stop within {self.stop_grace_s:g} s and its process was killed")
        if self.stop_reason == "wall_limit":
            return "error", f"{self._limit_text()}; {tail}"
        if self.stop_reason == "shutdown":
            return "cancelled", f"the server shut down; {tail}"
        return "cancelled", f"cancelled; {tail}"

    def _limit_text(self) -> str:
        return (f"the mission passed its wall-clock limit of {self.wall_limit_s:g} s "
                "(ROVER_MISSION_WALL_LIMIT_S)")

    def _final(self, report: dict[str, Any]) -> dict[str, Any]:
        if self.stop_reason != "wall_limit":
            return report
        own = str(report.get("message", ""))
        return {**report, "status": "error",
                "message": f"{self._limit_text()} and was stopped" + (f": {own}" if own else "")}

    def messages(self) -> Iterator[tuple[str, Any]]:
        """Yield ``("live", Telemetry | NewPlan)``, then ``("result", report)``,
        ``("error", message)`` or ``("killed", Killed)`` (told to stop and past its grace).

        Blocking; run in a thread. A child that dies without a result ends the stream silently
        (:meth:`join` gives its exit code).
        """
        while True:
            try:
                msg = self._child.recv(_POLL_S)
            except ChildCrashed:
                return
            except ChildError as exc:  # the mission raised (typed, traceback logged), or
                yield ("error", str(exc))  # its process did not start
                return
            if isinstance(msg, Event):
                try:
                    live = decode_live(msg.payload)
                except InvalidInput as exc:  # a child's bug: keep following the mission
                    log.error("mission process sent a bad live message: %s", exc)
                else:
                    yield ("live", live)
            elif msg is not None:
                yield ("result", self._final(dict(msg.payload)))
                return
            killed = self._check_deadlines()
            if killed is not None:
                yield ("killed", killed)
                return

    def join(self, timeout_s: float) -> int | None:
        """Wait for the child; kill it if it outlives ``timeout_s``. Returns its exit code."""
        code = self._child.join(timeout_s)
        self._child.close()
        return code

    def kill(self) -> None:
        self._child.kill()
