"""The live record of running missions: telemetry samples, events and re-plans, appended to
the Store as they happen.

The mission reader thread hands each live message (Telemetry, NewPlan) to :meth:`Recorder.live`; a
flusher thread commits what has arrived every ``flush_s / 2`` in one transaction, so a
``kill -9`` of the server loses less than ``flush_s`` (``ROVER_RECORD_FLUSH_S``, at most 1 s)
of a run. Events are read off the telemetry: a disengagement or a recovery (their counters
went up), a change of localization health; a new plan (its own message) is a ``plan``
event with its reason (the first and every re-plan). The final report, when the mission
ends, adds the engine's own event list.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any

from server.api.store import Store, json_safe
from server.mission.messages import LiveMessage, NewPlan

log = logging.getLogger(__name__)


class Recorder:
    """Batches the live record of missions into the Store.

    Args:
        store: Where the record goes.
        flush_s: Longest a record waits before it is committed (s).
    """

    def __init__(self, store: Store, flush_s: float) -> None:
        self.store = store
        self.flush_s = flush_s
        self._lock = threading.Lock()
        self._samples: list[tuple[Any, ...]] = []
        self._events: list[tuple[Any, ...]] = []
        self._plans: list[tuple[int, float, dict[str, Any]]] = []
        self._last: dict[int, dict[str, Any]] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="mission-recorder", daemon=True)
        self._thread.start()

    def live(self, mission_id: int, msg: LiveMessage) -> None:
        """Queue one live message of ``mission_id``: a telemetry sample (and the events read
        off it) or a new plan (and its "plan" event)."""
        now = time.time()
        if isinstance(msg, NewPlan):
            plan = json_safe(msg.path.to_dict())
            with self._lock:
                self._events.append((mission_id, now, "plan", json_safe(
                    {**msg.event.to_dict(), "status": msg.path.status,
                     "length_m": msg.path.length_m})))
                self._plans.append((mission_id, now, plan))
            return
        pose = msg.world_from_rover
        xyz = [json_safe(v) for v in (pose.x, pose.y, pose.z)]
        where = {"t_s": msg.t_s, "x": xyz[0], "y": xyz[1]}
        prev = self._last.get(mission_id, {"failures": 0, "recoveries": 0,
                                           "localization_health": "ok"})
        events = []
        for kind, n, was in (("disengagement", msg.failures, prev["failures"]),
                             ("recovery", msg.recoveries, prev["recoveries"])):
            if n > was:
                events.append((mission_id, now, kind, {**where, "count": n}))
        health = msg.localization_health
        if health != prev["localization_health"]:
            events.append((mission_id, now, "localization",
                           {**where, "health": health, "was": prev["localization_health"]}))
        with self._lock:
            self._samples.append((mission_id, now, msg.t_s, *xyz, json_safe(msg.to_dict())))
            self._events.extend(events)
            self._last[mission_id] = {
                "failures": max(prev["failures"], msg.failures),
                "recoveries": max(prev["recoveries"], msg.recoveries),
                "localization_health": health}

    def flush(self) -> None:
        """Commit everything queued so far (one transaction)."""
        with self._lock:
            samples, events, plans = self._samples, self._events, self._plans
            self._samples, self._events, self._plans = [], [], []
        try:
            self.store.append_records(samples, events, plans)
        except Exception:
            log.exception("could not record %d telemetry samples", len(samples))

    def forget(self, mission_id: int) -> None:
        """Flush, then drop the counters of an ended mission."""
        self.flush()
        with self._lock:
            self._last.pop(mission_id, None)

    def _run(self) -> None:
        while not self._stop.wait(self.flush_s / 2.0):
            self.flush()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self.flush()
