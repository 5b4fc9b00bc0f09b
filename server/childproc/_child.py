"""The child side: the process entry point and the :class:`Channel` a target talks through.

A target is a module-level function ``target(channel, *args)``. Its return value goes to the
parent as a :class:`Result`; an exception it raises goes as a :class:`Failure`. Either way the
process then ends with ``os._exit(0)``, skipping the interpreter's exit, where ompl, open3d and
pybullet can crash in their destructors (the answer has been sent by then).

This module runs in spawned children: it imports the standard library only.
"""

from __future__ import annotations

import contextlib
import os
import queue
import sys
import threading
from collections.abc import Callable, Iterator
from multiprocessing.connection import Connection
from typing import Any

from server.childproc._messages import Command, Event, Failure, Ready, Result, Stop

_END = object()  # the commands queue's end marker (Stop or the parent gone)


class Channel:
    """A target's link to its parent (child side).

    ``emit`` and ``reply`` may be called from any thread. ``commands()`` yields what the
    parent sends until it sends Stop or goes away; then ``stopping`` is set.
    """

    def __init__(self, to_parent: Connection, from_parent: Connection) -> None:
        self._to_parent = to_parent
        self._from_parent = from_parent
        self._send_lock = threading.Lock()
        self._inbox: queue.Queue[Any] = queue.Queue()
        self.stopping = threading.Event()
        threading.Thread(target=self._listen, name="childproc-listen", daemon=True).start()

    def _listen(self) -> None:
        while True:
            try:
                msg = self._from_parent.recv()
            except (EOFError, OSError):
                break  # the parent is gone: stop as if told to
            if isinstance(msg, Stop):
                break
            if isinstance(msg, Command):
                self._inbox.put(msg.payload)
        self.stopping.set()
        self._inbox.put(_END)

    def _send(self, msg: object) -> bool:
        with self._send_lock:
            try:
                self._to_parent.send(msg)
            except (BrokenPipeError, EOFError, OSError):
                return False  # the parent is gone; nobody to tell
        return True

    def emit(self, payload: Any) -> None:
        """Send a streamed update (an :class:`Event`)."""
        self._send(Event(payload))

    def reply(self, payload: Any) -> None:
        """Send an answer (a :class:`Result`); a payload that cannot be pickled becomes a Failure."""
        try:
            self._send(Result(payload))
        except Exception as exc:  # pickling failed before anything was written
            self.fail(exc)

    def fail(self, exc: BaseException) -> None:
        """Send an exception as a :class:`Failure` (type, message, traceback)."""
        self._send(Failure.from_exception(exc))

    def commands(self) -> Iterator[Any]:
        """Yield the parent's Command payloads until Stop or the parent's end (blocking)."""
        while True:
            item = self._inbox.get()
            if item is _END:
                self._inbox.put(_END)  # later callers end at once too
                return
            yield item

    def close(self) -> None:
        with self._send_lock:
            self._to_parent.close()


def serve(channel: Channel, handler: Callable[[Any], Any]) -> None:
    """Answer each Command with ``handler(payload)`` (a Result) or its exception (a Failure).

    For long-lived workers: one failing request does not end the child. Returns on Stop.
    """
    for payload in channel.commands():
        try:
            answer = handler(payload)
        except Exception as exc:
            channel.fail(exc)
        else:
            channel.reply(answer)


def child_entry(to_parent: Connection, from_parent: Connection,
                target: Callable[..., Any], args: tuple[Any, ...]) -> None:
    """Process body (spawned): Ready, run ``target(channel, *args)``, answer, ``os._exit(0)``."""
    try:
        channel = Channel(to_parent, from_parent)
        channel._send(Ready(os.getpid()))
        try:
            value = target(channel, *args)
        except BaseException as exc:  # every failure of the target is reported, typed
            channel.fail(exc)
        else:
            channel.reply(value)
        channel.close()
    finally:
        with contextlib.suppress(Exception):
            sys.stdout.flush()
            sys.stderr.flush()
        os._exit(0)
