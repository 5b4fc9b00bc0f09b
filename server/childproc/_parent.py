"""The parent side: :class:`Child`, one child process with one protocol, and :func:`run_in_child`.

Every harness of the project (mission runs, the API's plan worker, ``plan_in_subprocess`` and
campaign trials) drives its child through this class, so each gets the same guarantees:

- start timeout: a child that does not say :class:`Ready` within ``start_timeout_s`` is killed
  and :class:`ChildTimeout` raised;
- answer timeout: :meth:`Child.result` / :meth:`Child.call` kill a child that does not answer;
- stop: :meth:`Child.stop` asks the child to finish and kills it after ``grace_s``;
- errors: the child's exception comes back as the same typed exception where the parent knows
  the class (``reraise`` bases), else as :class:`ChildFailed`; its traceback goes to the log;
- crashes: a child that dies without answering (segfault, ``os._exit(1)``) raises
  :class:`ChildCrashed` with its exit code and signal.

Never "fork": ompl, open3d and pybullet hold threads and C++ state that a fork copies badly.
"""

from __future__ import annotations

import multiprocessing as mp
import threading
import time
from collections.abc import Callable, Iterator
from multiprocessing.connection import wait
from typing import Any

from server.childproc._child import child_entry
from server.childproc._errors import ChildCrashed, ChildTimeout, reraise
from server.childproc._messages import Command, Event, Failure, Ready, Result, Stop

START_METHODS = ("spawn", "forkserver")
"""Process start methods a child may use ("fork" is refused, see the module docstring)."""
DEFAULT_START_TIMEOUT_S = 120.0
"""Seconds a child may take from ``start()`` to :class:`Ready` (interpreter + target imports,
slow on a loaded machine: the mission module loads numpy, scipy and numba first)."""
DEFAULT_GRACE_S = 5.0
"""Seconds a child may take to end after it answered or was told to stop, before it is killed."""
_KILL_JOIN_S = 5.0


class Child:
    """Parent-side handle of one child process running ``target(channel, *args)``.

    ``recv``/``messages``/``result``/``call`` are for one reader thread; ``send``, ``stop``
    and ``kill`` may be called from any thread.

    Args:
        target: A module-level function ``target(channel, *args)`` (the child imports it).
        args: Its further arguments (picklable).
        name: What the child is, for messages and logs (``"planner worker"``).
        reraise: Exception bases that the parent re-raises as the child's own type
            (e.g. ``(EuropaNavError,)``); other exceptions become :class:`ChildFailed`.
        start_method: "spawn" or "forkserver".
        start_timeout_s: Seconds from :meth:`start` to the child's Ready.
        grace_s: Seconds :meth:`join` and :meth:`stop` wait before they kill.
        daemon: Whether the process is daemonic (killed when the parent exits; a daemonic
            child cannot start children of its own).
    """

    def __init__(
        self,
        target: Callable[..., Any],
        args: tuple[Any, ...] = (),
        *,
        name: str = "child",
        reraise: tuple[type[BaseException], ...] = (),
        start_method: str = "spawn",
        start_timeout_s: float = DEFAULT_START_TIMEOUT_S,
        grace_s: float = DEFAULT_GRACE_S,
        daemon: bool = True,
    ) -> None:
        if start_method not in START_METHODS:
            raise ValueError(f"start method must be one of {START_METHODS}, got {start_method!r}")
        if not start_timeout_s > 0.0 or not grace_s >= 0.0:
            raise ValueError(f"start_timeout_s must be > 0 and grace_s >= 0, got "
                             f"{start_timeout_s} and {grace_s}")
        ctx: Any = mp.get_context(start_method)
        self.name = name
        self.grace_s = grace_s
        self.start_timeout_s = start_timeout_s
        self._reraise = reraise
        self._from_child, child_send = ctx.Pipe(duplex=False)
        child_recv, self._to_child = ctx.Pipe(duplex=False)
        self._child_ends = (child_send, child_recv)
        self._proc = ctx.Process(target=child_entry, args=(child_send, child_recv, target, args),
                                 name=name.replace(" ", "-"), daemon=daemon)
        self._send_lock = threading.Lock()
        self._ready = False
        self._start_deadline = float("inf")
        self.killed = False
        """True once this handle killed the process (a timeout, or a stop past its grace)."""

    # ---- lifecycle ------------------------------------------------------------------------
    def start(self) -> None:
        """Spawn the process (returns at once; the start timeout runs from here)."""
        self._proc.start()
        self._start_deadline = time.monotonic() + self.start_timeout_s
        for end in self._child_ends:  # the child holds its own copies: EOF reaches each side
            end.close()

    @property
    def pid(self) -> int | None:
        return self._proc.pid

    @property
    def exitcode(self) -> int | None:
        """The exit code once ended (negative: killed by that signal), else None."""
        return self._proc.exitcode

    def is_alive(self) -> bool:
        return self._proc.is_alive()

    def kill(self) -> None:
        """SIGKILL the process (if it still runs) and reap it."""
        if self._proc.is_alive():
            self._proc.kill()
            self.killed = True
        self._proc.join(_KILL_JOIN_S)

    def join(self, grace_s: float | None = None) -> int | None:
        """Wait up to ``grace_s`` (default: the handle's) for the child to end, then kill it.

        Returns:
            Its exit code.
        """
        self._proc.join(self.grace_s if grace_s is None else grace_s)
        if self._proc.is_alive():
            self.kill()
        return self._proc.exitcode

    def stop(self, grace_s: float | None = None) -> int | None:
        """Tell the child to stop (:class:`Stop`), wait ``grace_s``, then kill. Returns the exit code."""
        self._send(Stop())
        return self.join(grace_s)

    def close(self) -> None:
        """Release the pipes (after the child ended)."""
        with self._send_lock:
            self._to_child.close()
        self._from_child.close()

    # ---- messages -------------------------------------------------------------------------
    def _send(self, msg: Command | Stop) -> bool:
        with self._send_lock:
            if self._to_child.closed:
                return False
            try:
                self._to_child.send(msg)
            except (BrokenPipeError, EOFError, OSError):
                return False
        return True

    def send(self, payload: Any) -> bool:
        """Send a :class:`Command`; False when the child is gone (nothing is raised)."""
        return self._send(Command(payload))

    def _crashed(self) -> ChildCrashed:
        self._proc.join(self.grace_s)
        if self._proc.is_alive():  # it closed its pipe but lingers: do not wait on it
            self.kill()
        return ChildCrashed(self.name, self._proc.exitcode)

    def recv(self, timeout_s: float | None = None) -> Event | Result | None:
        """The child's next :class:`Event` or :class:`Result`; None after ``timeout_s`` of silence.

        Raises:
            The child's own exception (re-raised typed) or ChildFailed, for a Failure.
            ChildCrashed: the child ended without sending anything more.
            ChildTimeout: the child did not start within ``start_timeout_s`` (it was killed).
        """
        end = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            now = time.monotonic()
            wait_s = None if end is None else max(0.0, end - now)
            if not self._ready:
                start_left = self._start_deadline - now
                if start_left <= 0.0:
                    self.kill()
                    raise ChildTimeout(f"the {self.name} process did not start within "
                                       f"{self.start_timeout_s:g} s; it was killed")
                wait_s = start_left if wait_s is None else min(wait_s, start_left)
            ready = wait([self._from_child, self._proc.sentinel], wait_s)
            if not ready:
                if end is not None and time.monotonic() >= end:
                    return None
                continue
            try:
                if not self._from_child.poll():
                    raise EOFError  # the process ended and its pipe holds nothing
                msg = self._from_child.recv()
            except (EOFError, OSError):
                raise self._crashed() from None
            if isinstance(msg, Ready):
                self._ready = True
            elif isinstance(msg, Failure):
                reraise(msg, self._reraise, self.name)
            elif isinstance(msg, Event | Result):
                return msg

    def messages(self) -> Iterator[Event | Result]:
        """Yield the child's messages up to and including its :class:`Result` (blocking)."""
        while True:
            msg = self.recv()
            if msg is None:
                continue
            yield msg
            if isinstance(msg, Result):
                return

    def result(self, timeout_s: float, on_event: Callable[[Any], None] | None = None) -> Any:
        """Wait for the child's next Result and return its payload; Events go to ``on_event``.

        Raises:
            ChildTimeout: no Result within ``timeout_s`` (the child is killed).
            And what :meth:`recv` raises.
        """
        end = time.monotonic() + timeout_s
        while True:
            left = end - time.monotonic()
            msg = self.recv(left) if left > 0.0 else None
            if msg is None:
                self.kill()
                raise ChildTimeout(f"the {self.name} process gave no answer within "
                                   f"{timeout_s:g} s; it was killed")
            if isinstance(msg, Result):
                return msg.payload
            if on_event is not None:
                on_event(msg.payload)

    def call(self, payload: Any, timeout_s: float,
             on_event: Callable[[Any], None] | None = None) -> Any:
        """Send a Command to a serving child and return its answer (see :meth:`result`)."""
        if not self.send(payload):
            raise self._crashed()
        return self.result(timeout_s, on_event)


def run_in_child(target: Callable[..., Any], *args: Any, name: str = "child",
                 timeout_s: float, reraise: tuple[type[BaseException], ...] = (),
                 start_method: str = "spawn", start_timeout_s: float | None = None,
                 grace_s: float = DEFAULT_GRACE_S, daemon: bool = True) -> Any:
    """Run ``target(channel, *args)`` in a fresh child process and return what it returns.

    ``start_timeout_s`` defaults to ``timeout_s``: unpickling the target imports its module
    (perhaps ompl or open3d) before the child says Ready. The other arguments are
    :class:`Child`'s.

    Raises:
        The target's exception (typed, per ``reraise``) or ChildFailed; ChildCrashed;
        ChildTimeout (no answer within ``timeout_s``: the child is killed).
    """
    child = Child(target, args, name=name, reraise=reraise, start_method=start_method,
                  start_timeout_s=timeout_s if start_timeout_s is None else start_timeout_s,
                  grace_s=grace_s, daemon=daemon)
    child.start()
    try:
        return child.result(timeout_s)
    finally:
        child.join()
        child.close()
