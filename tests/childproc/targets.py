"""Child targets for the childproc tests (module-level, so spawned children can import them)."""

from __future__ import annotations

import os
import signal
import time
from typing import Any

from server.childproc import Channel, serve


class TargetError(ValueError):
    """A typed error of the tests' own, re-raised by the parent when it allows ValueError."""


class Unpicklable:
    def __reduce__(self) -> Any:
        raise TypeError("this object refuses to be pickled")


class SleepOnUnpickle:
    """An argument whose unpickling in the child sleeps for an hour: a child stuck at start."""

    def __reduce__(self) -> Any:
        return (time.sleep, (3600.0,))


def double(channel: Channel, x: float) -> float:
    return 2.0 * x


def stream(channel: Channel, n: int) -> str:
    for i in range(n):
        channel.emit({"i": i})
    return "done"


def raise_typed(channel: Channel, message: str) -> None:
    raise TargetError(message)


def raise_key_error(channel: Channel) -> None:
    raise KeyError("no such key")


def return_unpicklable(channel: Channel) -> Any:
    return Unpicklable()


def exit_one(channel: Channel) -> None:
    os._exit(1)


def segfault(channel: Channel) -> None:
    os.kill(os.getpid(), signal.SIGSEGV)


def _square(x: Any) -> float:
    if not isinstance(x, int | float):
        raise TargetError(f"cannot square {x!r}")
    return float(x) ** 2


def squares(channel: Channel) -> None:
    serve(channel, _square)


def deaf_sleeper(channel: Channel) -> None:
    """Says it runs, then sleeps without ever reading the parent (ignores Stop)."""
    channel.emit("sleeping")
    time.sleep(3600.0)


def obedient_sleeper(channel: Channel) -> str:
    """Sleeps until the parent says Stop, then answers."""
    channel.emit("sleeping")
    channel.stopping.wait(3600.0)
    return "stopped"


def arg_ignored(channel: Channel, arg: Any) -> str:
    return "started"
