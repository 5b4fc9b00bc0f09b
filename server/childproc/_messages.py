"""The wire form between a parent and its child process: one frozen dataclass per message.

Parent -> child: :class:`Command` (a request or a control word), :class:`Stop`.
Child -> parent: :class:`Ready` (the child runs), :class:`Event` (a streamed update, e.g.
telemetry), :class:`Result` (an answer: the target's return value, or the reply to one
Command of a serving child), :class:`Failure` (an exception, as data).

Payloads travel pickled over a :mod:`multiprocessing` pipe, so they must be picklable;
everything else (the error transport, the framing) is these classes.
"""

from __future__ import annotations

import traceback as _traceback
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Command:
    """Parent -> child: one request or control word; read by ``Channel.commands()``."""

    payload: Any


@dataclass(frozen=True)
class Stop:
    """Parent -> child: finish now. ``Channel.commands()`` ends and ``Channel.stopping`` is set."""


@dataclass(frozen=True)
class Ready:
    """Child -> parent: the child process runs (its target module imported). ``pid`` is its id."""

    pid: int


@dataclass(frozen=True)
class Event:
    """Child -> parent: a streamed update that is not an answer (telemetry, progress)."""

    payload: Any


@dataclass(frozen=True)
class Result:
    """Child -> parent: an answer (the target's return value, or one Command's reply)."""

    payload: Any


@dataclass(frozen=True)
class Failure:
    """Child -> parent: an exception as data, never pickled as an object.

    Attributes:
        type_name: The exception class's ``__qualname__`` (``"OutsideMap"``).
        module: The module defining it (``"server.autonomy.errors"``).
        message: ``str(exc)``: what a user may see.
        traceback: The child's formatted traceback: for the log only, never for a response.
    """

    type_name: str
    module: str
    message: str
    traceback: str

    @classmethod
    def from_exception(cls, exc: BaseException) -> Failure:
        kind = type(exc)
        tb = "".join(_traceback.format_exception(kind, exc, exc.__traceback__))
        return cls(kind.__qualname__, kind.__module__, str(exc), tb)

    @property
    def summary(self) -> str:
        """``"TypeName: message"`` (no traceback)."""
        return f"{self.type_name}: {self.message}" if self.message else self.type_name


ChildMessage = Ready | Event | Result | Failure
ParentMessage = Command | Stop
