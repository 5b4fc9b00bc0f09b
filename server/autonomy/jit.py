"""Options and on-disk cache of the compiled (numba) kernels, stale-proof across modules.

numba's ``cache=True`` keys a function's cached machine code by the content of the one file
that defines it. The kernels here call and inline code and constants of other modules
(``planner/motion_kernel.py`` calls ``settle_kernel.py``, which freezes ``keep_out_grid.py``'s
record layout into its loops), so a change to a dependency left a stale kernel in the cache:
the keep-out verdicts of an updated checkout silently ignored the keep-outs until the
``__pycache__/*.nbi``/``*.nbc`` files were deleted.

This module makes the cache key of every kernel function cover all of ``KERNEL_SOURCES``:
it installs cache locators (the same places numba would use) whose source stamp is numba's own
stamp plus a sha256 of those files. Importing it is enough; the kernel modules take their
decorator options from ``JIT``. A new kernel module, or a module a kernel reads constants from,
is added to ``KERNEL_SOURCES`` (``tests/autonomy/test_jit.py`` checks the list is complete).
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any, Final

from numba.core import caching

_AUTONOMY: Final = Path(__file__).resolve().parent

KERNEL_SOURCES: Final[tuple[str, ...]] = (
    "keep_out_grid.py",
    "settle_kernel.py",
    "planner/motion_kernel.py",
    "hub_clearance.py",
    "mapping/map_kernels.py",
    "mapping/voxels.py",
)
"""Paths under ``server/autonomy`` of every file whose code or constants a kernel compiles in."""

KERNEL_MODULES: Final[frozenset[str]] = frozenset(
    {"server.autonomy.settle_kernel", "server.autonomy.planner.motion_kernel",
     "server.autonomy.mapping.map_kernels"}
)
"""Modules whose ``@numba.njit(**JIT)`` functions get the dependency-aware cache key."""

JIT: Final[dict[str, Any]] = {"cache": True, "nogil": True, "error_model": "numpy"}
"""``numba.njit`` options of every kernel function."""


def kernel_sources_digest() -> str:
    """sha256 (hex) over the names and bytes of ``KERNEL_SOURCES``, in order."""
    digest = hashlib.sha256()
    for rel in KERNEL_SOURCES:
        digest.update(rel.encode())
        digest.update((_AUTONOMY / rel).read_bytes())
    return digest.hexdigest()


_DIGEST: Final = kernel_sources_digest()


class _KernelStampMixin:
    """A locator that only serves the kernel modules and stamps them with all their sources."""

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> Any:
        if getattr(py_func, "__module__", None) not in KERNEL_MODULES:
            return None
        return super().from_function(py_func, py_file)  # type: ignore[misc]

    def get_source_stamp(self) -> Any:
        return (super().get_source_stamp(), _DIGEST)  # type: ignore[misc]


class KernelUserProvidedLocator(_KernelStampMixin, caching.UserProvidedCacheLocator):
    """``NUMBA_CACHE_DIR``, when set."""


class KernelInTreeLocator(_KernelStampMixin, caching.InTreeCacheLocator):
    """The module's ``__pycache__`` (the usual place)."""


class KernelUserWideLocator(_KernelStampMixin, caching.UserWideCacheLocator):
    """The user's cache folder, when ``__pycache__`` is not writable."""


_LOCATORS: Final = (KernelUserProvidedLocator, KernelInTreeLocator, KernelUserWideLocator)


def _install() -> None:
    classes = caching.CacheImpl._locator_classes
    for locator in reversed(_LOCATORS):
        if locator not in classes:
            classes.insert(0, locator)


_install()
