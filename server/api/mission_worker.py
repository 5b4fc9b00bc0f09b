"""One mission in its own process: the simulator and planner run there, the server stays up.

The mission process is a :class:`server.childproc.Child`. The parent (:class:`MissionRun`)
sends control words ("cancel", "pause", "resume") as Commands; the child streams telemetry
dicts as Events and ends with one Result (the report) or a Failure (the error's type and
message; its traceback goes to the log). A crash of pybullet/ompl in the child ends only the
child; the parent sees it end without a result and records an ``error``.

This module is imported by the web process and by the spawned child: it stays light at import
time (the simulator loads in the child only).
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from server.api.store import json_safe
from server.childproc import Channel, Child, ChildCrashed, ChildError, Event

CONTROL_WORDS = ("cancel", "pause", "resume")


def _report(result: Any) -> dict[str, Any]:
    """The stored report of a MissionResult: its JSON plus every plan and the track."""
    report = dict(result.to_dict())
    report["metrics"] = dict(result.metrics)
    report["plans"] = [p.to_dict() for p in result.plans]
    report["track"] = [p.to_dict() for p in result.track]
    return dict(json_safe(report))


def _mission_child(channel: Channel, config: dict[str, Any]) -> dict[str, Any]:
    """Body of the mission process: run the mission, stream telemetry, return the report."""
    # pybullet, ompl and open3d load in the mission process only, never in the web process.
    from server.mission import MissionConfig, MissionControl, run_mission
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
    cfg = MissionConfig(**{k: v for k, v in config.items() if k != "out_dir"})
    if config.get("out_dir"):
        cfg.out_dir = Path(config["out_dir"])
    if config.get("goals") is not None:
        cfg.goals = [(float(g[0]), float(g[1])) for g in config["goals"]]
    result = run_mission(cfg, open_sim_world, control, on_telemetry=lambda t: channel.emit(json_safe(t.to_dict())))
    return _report(result)


class MissionRun:
    """Parent-side handle of one mission process.

    Args:
        config: MissionConfig fields as a dict (``MissionConfig.to_dict`` format).
    """

    def __init__(self, config: dict[str, Any]) -> None:
        self._child = Child(_mission_child, (config,), name="mission")

    def start(self) -> None:
        self._child.start()

    def send(self, word: str) -> None:
        """Send a control word ("cancel", "pause", "resume"); ignored once the child ended."""
        if word not in CONTROL_WORDS:
            raise ValueError(f"unknown control word {word!r}; use one of {CONTROL_WORDS}")
        self._child.send(word)

    def messages(self) -> Iterator[tuple[str, Any]]:
        """Yield ``("telemetry", dict)``, then ``("result", report)`` or ``("error", message)``.

        Blocking; run in a thread. A child that dies without a result ends the stream silently
        (:meth:`join` gives its exit code).
        """
        try:
            for msg in self._child.messages():
                yield ("telemetry" if isinstance(msg, Event) else "result", msg.payload)
        except ChildCrashed:
            return
        except ChildError as exc:  # the mission raised (typed, traceback logged) or timed out
            yield ("error", str(exc))

    def join(self, timeout_s: float) -> int | None:
        """Wait for the child; kill it if it outlives ``timeout_s``. Returns its exit code."""
        code = self._child.join(timeout_s)
        self._child.close()
        return code

    def kill(self) -> None:
        self._child.kill()
