"""Wall and CPU seconds per named stage of a map build, summed over repeated calls.

``with timer.stage("carve"): ...`` adds to ``timer.times["carve_s"]`` (wall) and
``timer.times["carve_cpu_s"]`` (this process's CPU time over all threads: the figure that
does not depend on what else the machine runs), and sets ``timer.times["carve_peak_rss_mb"]``
to the process's peak RSS so far at the block's end (the first stage whose value reaches
the final peak is the one that set it). ``rover bench map`` reports them.
"""

from __future__ import annotations

import resource
import time
from collections.abc import Iterator
from contextlib import contextmanager


class StageTimer:
    """Accumulated ``<stage>_s`` and ``<stage>_cpu_s`` of the stages timed so far."""

    def __init__(self) -> None:
        self.times: dict[str, float] = {}

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        """Time the block as stage ``name`` (added to earlier blocks of the same name)."""
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            yield
        finally:
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            self.times[f"{name}_s"] = self.times.get(f"{name}_s", 0.0) + wall
            self.times[f"{name}_cpu_s"] = self.times.get(f"{name}_cpu_s", 0.0) + cpu
            self.times[f"{name}_peak_rss_mb"] = peak_rss_mb()


def peak_rss_mb() -> float:
    """This process's peak resident set size so far (MB, ``ru_maxrss``)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
