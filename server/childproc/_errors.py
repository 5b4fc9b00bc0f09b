"""What a parent sees when its child fails: typed errors, and the child's own errors re-raised.

A child's exception crosses the pipe as a :class:`~server.childproc._messages.Failure`
(class name, module, message, traceback). :func:`reraise` turns it back into the same typed
exception when the parent knows the class (it is already imported there and derives from one
of the bases the caller allows), else into :class:`ChildFailed`. The traceback goes to the
log, never into the exception's message.
"""

from __future__ import annotations

import logging
import signal
import sys
from typing import NoReturn

from server.childproc._messages import Failure

log = logging.getLogger("server.childproc")


class ChildError(Exception):
    """Base of the errors about a child process itself (not raised by its target)."""


class ChildFailed(ChildError):
    """The child's target raised an exception of a type the parent does not re-raise.

    ``str(self)`` is ``"TypeName: message"``; ``traceback`` is the child's, for logs.
    """

    def __init__(self, failure: Failure) -> None:
        super().__init__(failure.summary)
        self.type_name = failure.type_name
        self.message = failure.message
        self.traceback = failure.traceback


class ChildCrashed(ChildError):
    """The child ended without answering (a segfault, ``os._exit``, an OOM kill)."""

    def __init__(self, name: str, exitcode: int | None) -> None:
        super().__init__(f"the {name} process ended without an answer ({describe_exit(exitcode)})")
        self.exitcode = exitcode


class ChildTimeout(ChildError):
    """The child did not start, answer or stop in time; it has been killed."""


def describe_exit(exitcode: int | None) -> str:
    """``"exit code 1"``, ``"exit code -11, killed by signal SIGSEGV"`` or ``"still running"``."""
    if exitcode is None:
        return "still running"
    text = f"exit code {exitcode}"
    if exitcode < 0:
        try:
            text += f", killed by signal {-exitcode} ({signal.Signals(-exitcode).name})"
        except ValueError:
            text += f", killed by signal {-exitcode}"
    return text


def known_class(failure: Failure, bases: tuple[type[BaseException], ...]) -> type | None:
    """The failure's exception class if it is imported here and derives from one of ``bases``."""
    obj: object = sys.modules.get(failure.module)
    for part in failure.type_name.split("."):
        obj = getattr(obj, part, None)
    if isinstance(obj, type) and bases and issubclass(obj, bases):
        return obj
    return None


def reraise(failure: Failure, bases: tuple[type[BaseException], ...], name: str) -> NoReturn:
    """Raise the failure as its own typed exception (when known) or as :class:`ChildFailed`.

    Args:
        failure: What the child sent.
        bases: Exception bases the caller re-raises as themselves (e.g. ``(EuropaNavError,)``).
        name: The child's name, for the log line.
    """
    cls = known_class(failure, bases)
    if cls is not None:
        try:
            exc = cls(failure.message)
        except Exception:  # a constructor that takes other arguments: report it untyped
            cls = None
        else:
            log.debug("%s raised %s\n%s", name, failure.summary, failure.traceback)
            raise exc
    log.warning("%s raised %s\n%s", name, failure.summary, failure.traceback)
    raise ChildFailed(failure)
