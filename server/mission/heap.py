"""Give the heap's freed memory back to the system (glibc ``malloc_trim``).

A mission frees large amounts of C and C++ memory in blocks the allocator keeps for reuse:
the site generator's temporaries, the survey map's load, each plan's settle and motion
arrays. glibc returns a freed block to the system only when it lies at the top of the heap
or was mapped on its own, so the resident set stays at its high-water mark. On a site-1
mission (40 m) ``malloc_trim(0)`` gives back ~55 MB after the world opens and ~60 MB after
the first plan (``scripts/rss_makeup.py``, docs/benchmarks.md, issue 20). Elsewhere (no
glibc) this does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
from typing import Any

_LIBC: Any = None


def _trim_fn() -> Any:
    global _LIBC
    if _LIBC is None:
        name = ctypes.util.find_library("c")
        try:
            _LIBC = ctypes.CDLL(name) if name else False
        except OSError:
            _LIBC = False
    fn = getattr(_LIBC, "malloc_trim", None) if _LIBC else None
    return fn


def release_freed_memory() -> bool:
    """Return freed heap pages to the system; True if the C library could (glibc)."""
    fn = _trim_fn()
    if fn is None:
        return False
    fn(0)
    return True
