"""One way to run work in a child process: one protocol, one error transport, timeouts, kills.

A layer-0 package (standard library only): the engine, the mission layer, campaigns and the
API all use it. The parent holds a :class:`Child`; the child runs ``target(channel, *args)``
and talks through its :class:`Channel`. Messages are the dataclasses of ``_messages``.
Children end with ``os._exit`` once they answered, so a C++ crash at interpreter exit
(ompl 1.7.0 does this after planning) never reaches the parent.
"""

from server.childproc._child import Channel, serve
from server.childproc._errors import (
    ChildCrashed,
    ChildError,
    ChildFailed,
    ChildTimeout,
    describe_exit,
)
from server.childproc._messages import Command, Event, Failure, Ready, Result, Stop
from server.childproc._parent import (
    DEFAULT_GRACE_S,
    DEFAULT_START_TIMEOUT_S,
    START_METHODS,
    Child,
    run_in_child,
)

__all__ = [
    "DEFAULT_GRACE_S",
    "DEFAULT_START_TIMEOUT_S",
    "START_METHODS",
    "Channel",
    "Child",
    "ChildCrashed",
    "ChildError",
    "ChildFailed",
    "ChildTimeout",
    "Command",
    "Event",
    "Failure",
    "Ready",
    "Result",
    "Stop",
    "describe_exit",
    "run_in_child",
    "serve",
]
