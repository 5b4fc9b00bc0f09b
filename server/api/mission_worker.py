"""One mission in its own process: the simulator and planner run there, the server stays up.

The parent (:class:`MissionRun`) sends control words ("cancel", "pause", "resume") on one
pipe; the child sends ``("telemetry", dict)`` messages and finally one ``("result", dict)``
or ``("error", message)`` on another. A crash of pybullet/ompl in the child ends only the
child; the parent sees the pipe close without a result and records an ``error``.

This module is imported by the spawned child: it must stay light (stdlib at import time).
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import threading
import traceback
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

CONTROL_WORDS = ("cancel", "pause", "resume")


def _report(result: Any) -> dict[str, Any]:
    """The stored report of a MissionResult: its JSON plus every plan and the track."""
    from server.api.store import json_safe

    report = dict(result.to_dict())
    report["metrics"] = dict(result.metrics)
    report["plans"] = [p.to_dict() for p in result.plans]
    report["track"] = [p.to_dict() for p in result.track]
    return dict(json_safe(report))


def _child_main(config: dict[str, Any], control_conn: Connection, data_conn: Connection) -> None:
    """Entry point of the mission process (spawned). Always ends with ``os._exit(0)``."""
    send_lock = threading.Lock()

    def send(msg: tuple[str, Any]) -> None:
        with send_lock, contextlib.suppress(BrokenPipeError, EOFError, OSError):
            data_conn.send(msg)

    try:
        from server.api.store import json_safe
        from server.sim.mission import run_mission
        from server.sim.mission_types import MissionConfig, MissionControl

        control = MissionControl()

        def listen() -> None:
            while True:
                try:
                    word = control_conn.recv()
                except (EOFError, OSError):
                    control.cancel()  # the parent is gone: stop the rover
                    return
                if word == "cancel":
                    control.cancel()
                elif word == "pause":
                    control.pause()
                elif word == "resume":
                    control.resume()

        threading.Thread(target=listen, name="mission-control", daemon=True).start()
        cfg = MissionConfig(**{k: v for k, v in config.items() if k != "out_dir"})
        if config.get("out_dir"):
            cfg.out_dir = Path(config["out_dir"])
        if config.get("goals") is not None:
            cfg.goals = [(float(g[0]), float(g[1])) for g in config["goals"]]
        result = run_mission(
            cfg, control, on_telemetry=lambda t: send(("telemetry", json_safe(t.to_dict())))
        )
        send(("result", _report(result)))
    except BaseException as exc:  # report every failure; the parent records it
        from server.autonomy.errors import EuropaNavError

        if isinstance(exc, EuropaNavError):
            send(("error", f"{type(exc).__name__}: {exc}"))
        else:
            send(("error", f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=8)}"))
    finally:
        try:
            data_conn.close()
        finally:
            os._exit(0)


class MissionRun:
    """Parent-side handle of one mission process.

    Args:
        config: MissionConfig fields as a dict (``MissionConfig.to_dict`` format).
    """

    def __init__(self, config: dict[str, Any]) -> None:
        ctx = mp.get_context("spawn")
        self._control_recv, self._control_send = ctx.Pipe(duplex=False)
        self._data_recv, self._data_send = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(
            target=_child_main,
            args=(config, self._control_recv, self._data_send),
            name="rover-mission",
            daemon=True,
        )
        self._lock = threading.Lock()

    def start(self) -> None:
        self._proc.start()
        # The child holds its own copies; closing ours lets EOF reach each side.
        self._control_recv.close()
        self._data_send.close()

    def send(self, word: str) -> None:
        """Send a control word ("cancel", "pause", "resume"); ignored once the child ended."""
        if word not in CONTROL_WORDS:
            raise ValueError(f"unknown control word {word!r}; use one of {CONTROL_WORDS}")
        with self._lock, contextlib.suppress(BrokenPipeError, OSError):
            self._control_send.send(word)

    def messages(self) -> Any:
        """Yield the child's messages until its pipe closes (blocking; run in a thread)."""
        while True:
            try:
                yield self._data_recv.recv()
            except (EOFError, OSError):
                return

    def join(self, timeout_s: float) -> int | None:
        """Wait for the child; kill it if it outlives ``timeout_s``. Returns its exit code."""
        self._proc.join(timeout_s)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join(5.0)
        with self._lock:
            self._control_send.close()
        self._data_recv.close()
        return self._proc.exitcode

    def kill(self) -> None:
        if self._proc.is_alive():
            self._proc.kill()
