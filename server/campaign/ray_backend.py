"""The Ray backend: the same trials as Ray tasks on a cluster (``--ray-address``).

Ray is an optional extra (``pip install europa-nav[ray]``) and is imported only here, when a
Ray address is given. Each Ray task runs ``execute_trial`` exactly as the local pool does (a
fresh child process per trial on the Ray node), so a trial's result does not depend on the
backend. Every node needs europa-nav importable; for a local head the driver passes its own
import root through the runtime environment's PYTHONPATH.
"""

from __future__ import annotations

import os
import traceback
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import server
from server.autonomy.errors import InvalidInput
from server.campaign.executor import START_METHODS, TrialFn, execute_trial
from server.campaign.trials import TrialConfig, TrialRecord


def _import_ray() -> Any:
    try:
        import ray  # heavy and optional (the "ray" extra): only when a cluster is given
    except ImportError:
        raise InvalidInput(
            "--ray-address needs Ray: pip install 'europa-nav[ray]' (or run without it to use "
            "the local process pool)"
        ) from None
    return ray


def _project_root() -> str:
    return str(Path(server.__file__).resolve().parent.parent)


class RayBackend:
    """Run trials as Ray tasks (one CPU each).

    Args:
        address: Ray cluster address, e.g. "127.0.0.1:6379" or "ray://head:10001".
        start_method: multiprocessing start method for the per-trial child on the node.
        max_in_flight: Tasks submitted at once; None = all (Ray queues them by CPUs).
    """

    name = "ray"

    def __init__(
        self, address: str, start_method: str = "spawn", max_in_flight: int | None = None
    ) -> None:
        if not address:
            raise InvalidInput("--ray-address is empty: give host:port of a Ray head")
        if start_method not in START_METHODS:
            raise InvalidInput(f"start method must be one of {START_METHODS}, got {start_method}")
        if max_in_flight is not None and max_in_flight < 1:
            raise InvalidInput(f"max_in_flight must be >= 1, got {max_in_flight}")
        self.address = address
        self.start_method = start_method
        self.max_in_flight = max_in_flight

    def run(
        self,
        trial_fn: TrialFn,
        trials: Sequence[TrialConfig],
        tick: Callable[[], None] = lambda: None,
    ) -> Iterator[TrialRecord]:
        """Yield one record per trial as each finishes."""
        ray = _import_ray()
        pythonpath = os.pathsep.join(
            p for p in (_project_root(), os.environ.get("PYTHONPATH", "")) if p
        )
        ray.init(
            address=self.address,
            log_to_driver=False,
            runtime_env={"env_vars": {"PYTHONPATH": pythonpath}},
        )
        remote = ray.remote(num_cpus=1, max_retries=0)(execute_trial)
        queue = list(trials)
        limit = self.max_in_flight or max(1, len(queue))
        in_flight: dict[Any, TrialConfig] = {}
        try:
            while queue or in_flight:
                while queue and len(in_flight) < limit:
                    t = queue.pop(0)
                    ref = remote.remote(trial_fn, t, self.start_method, self.name)
                    in_flight[ref] = t
                done, _ = ray.wait(list(in_flight), num_returns=1, timeout=1.0)
                for ref in done:
                    t = in_flight.pop(ref)
                    try:
                        yield ray.get(ref)
                    except Exception:  # the task or its Ray worker died
                        yield TrialRecord(t, "error", None, traceback.format_exc(), "", 0.0, "ray")
                tick()
        finally:
            for ref in in_flight:
                ray.cancel(ref, force=True)
            ray.shutdown()
