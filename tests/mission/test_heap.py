"""release_freed_memory: freed heap blocks go back to the system (glibc)."""

from __future__ import annotations

import numpy as np
import psutil
import pytest

from server.mission.heap import release_freed_memory

BLOCK = 64 * 1024  # below glibc's mmap threshold: served from the heap
N = 1600  # 100 MB


def _rss_mb() -> float:
    return psutil.Process().memory_info().rss / 2**20


def test_freed_heap_blocks_are_returned() -> None:
    if not release_freed_memory():
        pytest.skip("no malloc_trim in this C library (not glibc)")
    blocks = [np.ones(BLOCK, dtype=np.uint8) for _ in range(N)]
    keep = blocks[-1]  # pins the heap's top: glibc's own trim at free() cannot return the rest
    del blocks
    before = _rss_mb()
    assert release_freed_memory()
    after = _rss_mb()
    assert keep[0] == 1
    # ~100 MB was freed in the middle of the heap; without the trim the RSS keeps it.
    assert before - after > 60.0, (before, after)
