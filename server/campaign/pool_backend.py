"""The local backend: up to ``workers`` trials at once, each in its own child process.

Worker threads only wait on their child processes (see ``server.campaign.executor``); the
trials themselves run in separate 'spawn'/'forkserver' processes, so a crash or a hang in
one trial never reaches the campaign process.
"""

from __future__ import annotations

import threading
import traceback
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait

from server.autonomy.errors import InvalidInput
from server.campaign.executor import START_METHODS, TrialFn, execute_trial
from server.campaign.trials import TrialConfig, TrialRecord


class PoolBackend:
    """Run trials on this machine.

    Args:
        workers: Trials run at the same time (>= 1).
        start_method: multiprocessing start method, "spawn" (default) or "forkserver".
    """

    name = "pool"

    def __init__(self, workers: int = 2, start_method: str = "spawn") -> None:
        if workers < 1:
            raise InvalidInput(f"--workers must be >= 1, got {workers}")
        if start_method not in START_METHODS:
            raise InvalidInput(f"start method must be one of {START_METHODS}, got {start_method}")
        self.workers = workers
        self.start_method = start_method

    def run(
        self,
        trial_fn: TrialFn,
        trials: Sequence[TrialConfig],
        tick: Callable[[], None] = lambda: None,
    ) -> Iterator[TrialRecord]:
        """Yield one record per trial as each finishes (submission order is trial order)."""
        cancel = threading.Event()
        pool = ThreadPoolExecutor(max_workers=self.workers, thread_name_prefix="trial")
        futures: dict[Future[TrialRecord], TrialConfig] = {
            pool.submit(execute_trial, trial_fn, t, self.start_method, self.name, cancel): t
            for t in trials
        }
        pending = set(futures)
        try:
            while pending:
                done, pending = wait(pending, timeout=1.0, return_when=FIRST_COMPLETED)
                for fut in sorted(done, key=lambda f: futures[f].trial_id):
                    try:
                        yield fut.result()
                    except Exception:  # the executor itself failed (e.g. could not spawn)
                        yield TrialRecord(
                            futures[fut], "error", None, traceback.format_exc(), "", 0.0, self.name
                        )
                tick()
        finally:
            cancel.set()
            for fut in pending:
                fut.cancel()
            pool.shutdown(wait=True, cancel_futures=True)
