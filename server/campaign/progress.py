"""A plain-text progress bar with an ETA, written to stderr.

On a terminal the bar redraws in place (carriage return); otherwise (CI logs, files) it
prints one line per finished trial. The ETA is the remaining trial count times the mean wall
time between completions in this run, which already accounts for parallel workers.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

from server.campaign.trials import TrialRecord

BAR_WIDTH = 24


def format_duration(seconds: float) -> str:
    """'1h02m', '3m07s' or '42s' for a duration in seconds."""
    s = max(0, int(round(seconds)))
    if s >= 3600:
        return f"{s // 3600}h{(s % 3600) // 60:02d}m"
    if s >= 60:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s}s"


class ProgressBar:
    """Progress of a campaign run.

    Args:
        total: All trials of the campaign.
        already_done: Trials found finished in the store (skipped this run).
        label: Campaign name shown first.
        stream: Where to write (stderr by default).
        enabled: False writes nothing.
    """

    def __init__(
        self,
        total: int,
        already_done: int = 0,
        label: str = "campaign",
        stream: TextIO | None = None,
        enabled: bool = True,
    ) -> None:
        self.total = total
        self.already_done = already_done
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.done_now = 0
        self.errors = 0
        self.failed = 0
        self.t0 = time.monotonic()
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last = ""

    @property
    def done(self) -> int:
        return self.already_done + self.done_now

    def eta_s(self) -> float | None:
        """Seconds left, or None before the first completion of this run."""
        if self.done_now == 0:
            return None
        per = (time.monotonic() - self.t0) / self.done_now
        return per * (self.total - self.done)

    def line(self) -> str:
        frac = self.done / self.total if self.total else 1.0
        filled = int(round(frac * BAR_WIDTH))
        bar = "#" * filled + "-" * (BAR_WIDTH - filled)
        eta = self.eta_s()
        eta_txt = "?" if eta is None else format_duration(eta)
        return (
            f"{self.label} [{bar}] {self.done}/{self.total} "
            f"({self.failed} failed, {self.errors} errors) "
            f"elapsed {format_duration(time.monotonic() - self.t0)}, ETA {eta_txt}{self._last}"
        )

    def update(self, rec: TrialRecord) -> None:
        """Count one finished trial and redraw."""
        self.done_now += 1
        if rec.state == "error":
            self.errors += 1
            self._last = f" | {rec.trial.trial_id}: error"
        else:
            status = str((rec.result or {}).get("status", "?"))
            if status == "failed":
                self.failed += 1
            self._last = f" | {rec.trial.trial_id}: {status} in {format_duration(rec.wall_s)}"
        self._write(newline=not self._tty)

    def tick(self) -> None:
        """Redraw the elapsed time (terminal only)."""
        if self._tty:
            self._write(newline=False)

    def close(self) -> None:
        if self.enabled and self._tty:
            self.stream.write("\n")
            self.stream.flush()

    def _write(self, newline: bool) -> None:
        if not self.enabled:
            return
        text = self.line()
        self.stream.write(text + "\n" if newline else "\r" + text + "\x1b[K")
        self.stream.flush()
