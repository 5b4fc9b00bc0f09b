"""The live record of running missions: telemetry samples, events and re-plans, appended to
the Store as they happen.

The mission reader thread hands each telemetry message to :meth:`Recorder.telemetry`; a
flusher thread commits what has arrived every ``flush_s / 2`` in one transaction, so a
``kill -9`` of the server loses less than ``flush_s`` (``ROVER_RECORD_FLUSH_S``, at most 1 s)
of a run. Events are read off the telemetry: a disengagement or a recovery (their counters
went up), a new plan (``plan``: the first and every re-plan), a change of localization
health. The final report, when the mission ends, adds the engine's own event list.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any

from server.api.store import Store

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

    def telemetry(self, mission_id: int, tel: dict[str, Any]) -> None:
        """Queue one telemetry message of ``mission_id`` (its sample, events and new plan)."""
        now = time.time()
        pose = tel.get("world_from_rover") or {}
        xyz = [pose.get(k) if isinstance(pose.get(k), int | float) else None
               for k in ("x", "y", "z")]
        sample = {k: v for k, v in tel.items() if k != "new_plan"}
        t_s = tel.get("t_s")
        where = {"t_s": t_s, "x": xyz[0], "y": xyz[1]}
        prev = self._last.get(mission_id, {"failures": 0, "recoveries": 0,
                                           "localization_health": "ok"})
        events = []
        for counter, kind in (("failures", "disengagement"), ("recoveries", "recovery")):
            n = tel.get(counter)
            if isinstance(n, int) and n > prev[counter]:
                events.append((mission_id, now, kind, {**where, "count": n}))
        health = tel.get("localization_health")
        if health is not None and health != prev["localization_health"]:
            events.append((mission_id, now, "localization",
                           {**where, "health": health, "was": prev["localization_health"]}))
        plan = tel.get("new_plan")
        if plan is not None:
            events.append((mission_id, now, "plan",
                           {**where, "status": plan.get("status"),
                            "length_m": plan.get("length_m")}))
        with self._lock:
            self._samples.append((mission_id, now, t_s, *xyz, sample))
            self._events.extend(events)
            if plan is not None:
                self._plans.append((mission_id, now, plan))
            self._last[mission_id] = {
                "failures": max(prev["failures"], tel.get("failures") or 0),
                "recoveries": max(prev["recoveries"], tel.get("recoveries") or 0),
                "localization_health": health or prev["localization_health"]}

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
