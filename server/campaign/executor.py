"""Run one trial in a fresh child process and turn whatever happens into a TrialRecord.

Each trial gets its own process (a :class:`server.childproc.Child`: multiprocessing 'spawn' by
default, or 'forkserver'; never 'fork': pybullet and ompl hold threads and GL/C++ state that a
fork copies badly). The child redirects its stdout/stderr to a log file, runs the trial
function, sends the JSON-checked result back and leaves with ``os._exit(0)``, skipping the
interpreter exit where ompl/open3d/pybullet can crash. A child that raises (``"Type: message"``,
the traceback in the log), dies (segfault, OOM kill) or passes its wall-clock limit becomes an
"error" record; nothing here raises for a bad trial.

Both backends use this: the local pool calls it from its worker threads, Ray calls it inside
a Ray task, so a trial's result does not depend on the backend.
"""

from __future__ import annotations

import json
import os
import tempfile
import threading
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

from server.autonomy.errors import InvalidInput
from server.campaign.trials import TrialConfig, TrialRecord
from server.childproc import (
    START_METHODS,
    Channel,
    Child,
    ChildCrashed,
    ChildError,
    Result,
    describe_exit,
)

TrialFn = Callable[[TrialConfig], dict[str, Any]]
LOG_TAIL_CHARS = 4000
_POLL_S = 0.5
_END_GRACE_S = 10.0  # seconds a trial process may take to exit after it answered
THREAD_ENV_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
"""Thread-count variables set in each trial process (see ``threads``)."""


def _trial_child(channel: Channel, trial_fn: TrialFn, trial: TrialConfig, log_path: str,
                 threads: int) -> dict[str, Any]:
    """Child process body: log to ``log_path``, run the trial, return its JSON-checked result."""
    for var in THREAD_ENV_VARS:  # before the trial imports open3d / small_gicp / ompl
        os.environ[var] = str(threads)
    fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)
    try:
        result = trial_fn(trial)
        if not isinstance(result, dict):
            raise TypeError(f"trial function returned {type(result).__name__}, not a dict")
        return dict(json.loads(json.dumps(result)))
    except BaseException:
        traceback.print_exc()  # into the trial's log, whose tail the record keeps
        raise


def _tail(path: Path) -> str:
    try:
        with path.open("rb") as f:
            f.seek(0, os.SEEK_END)
            size = f.tell()
            f.seek(max(0, size - LOG_TAIL_CHARS))
            return f.read().decode("utf-8", errors="replace")
    except OSError:
        return ""


def execute_trial(
    trial_fn: TrialFn,
    trial: TrialConfig,
    start_method: str = "spawn",
    backend: str = "pool",
    cancel: threading.Event | None = None,
    threads: int = 1,
) -> TrialRecord:
    """Run ``trial_fn(trial)`` in a child process; never raises for a failing trial.

    Args:
        trial_fn: Module-level (picklable) function TrialConfig -> JSON-able dict.
        trial: The trial to run.
        start_method: "spawn" or "forkserver".
        backend: Label stored with the record ("pool" or "ray").
        cancel: When set, the child is killed and the record says "cancelled".
        threads: OpenMP/BLAS threads of the trial process (OMP_NUM_THREADS, ...); 1 keeps
            parallel trials from oversubscribing the cores and the result thread-independent.

    Returns:
        A TrialRecord with state "done" or "error".
    """
    if start_method not in START_METHODS:
        raise InvalidInput(f"start method must be one of {START_METHODS}, got {start_method!r}")
    if threads < 1:
        raise InvalidInput(f"threads per trial must be >= 1, got {threads}")
    with tempfile.TemporaryDirectory(prefix="europa-trial-") as tmp:
        log_path = Path(tmp) / "trial.log"
        child = Child(_trial_child, (trial_fn, trial, str(log_path), threads),
                      name=f"trial {trial.trial_id}", start_method=start_method,
                      start_timeout_s=trial.wall_timeout_s,  # its imports count as its run
                      grace_s=_END_GRACE_S, daemon=False)  # a trial may start children
        t0 = time.monotonic()
        child.start()
        body: dict[str, Any] | None = None
        reason = ""
        try:
            deadline = t0 + trial.wall_timeout_s
            while True:
                if cancel is not None and cancel.is_set():
                    reason = "cancelled before it finished"
                    break
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    reason = f"timed out after the wall-clock limit of {trial.wall_timeout_s:g} s"
                    break
                try:
                    msg = child.recv(min(remaining, _POLL_S))
                except ChildCrashed as exc:
                    reason = ("the trial process died without a result "
                              f"({describe_exit(exc.exitcode)})")
                    break
                except ChildError as exc:  # the trial raised (its traceback is in the log)
                    reason = str(exc)
                    break
                if isinstance(msg, Result):
                    body = msg.payload
                    break
            wall_s = time.monotonic() - t0
        finally:
            if body is not None:
                child.join()
            child.kill()
            child.close()
        log_tail = _tail(log_path)
    if body is None:
        return TrialRecord(trial, "error", None, reason, log_tail, wall_s, backend)
    return TrialRecord(trial, "done", body, None, log_tail, wall_s, backend)
