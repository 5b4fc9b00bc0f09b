"""The control handle of a running mission: cancel, pause and resume from any thread."""

from __future__ import annotations

import threading


class MissionControl:
    """Thread-safe cancel / pause / resume handle for a running mission.

    The mission loop polls it every control step; on pause or cancel the rover is
    commanded to a stop (zero twist) before the loop waits or ends.
    """

    def __init__(self) -> None:
        self._cancel = threading.Event()
        self._running = threading.Event()
        self._running.set()

    def cancel(self) -> None:
        self._cancel.set()
        self._running.set()  # wake a paused loop so it can end

    def pause(self) -> None:
        self._running.clear()

    def resume(self) -> None:
        self._running.set()

    @property
    def cancelled(self) -> bool:
        return self._cancel.is_set()

    @property
    def paused(self) -> bool:
        return not self._running.is_set()

    def wait_while_paused(self, timeout_s: float = 0.1) -> None:
        """Block up to timeout_s while paused (returns at once when running)."""
        self._running.wait(timeout_s)
