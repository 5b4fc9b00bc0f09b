import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.localization.keyframe_clouds import KeyframeClouds


def test_back_and_forth_keeps_memory_bounded_by_place() -> None:
    store = KeyframeClouds(keep_recent=20, spacing_m=1.0)
    n = 3000
    # Back and forth along a 10 m line, a keyframe every 0.25 m: 300 passes.
    s = np.arange(n) * 0.25 % 20.0
    xy = np.where(s <= 10.0, s, 20.0 - s)
    pos = np.column_stack([xy, np.zeros(n), np.zeros(n)])
    cloud = np.ones((100, 3))
    for k in range(n):
        store.add(k, cloud * k, pos[: k + 1])
    # The newest 20 plus at most one per metre of the line.
    assert len(store) <= 20 + 11
    assert all(k in store for k in range(n - 20, n))
    kept_old = [k for k in store.stored_keys() if k < n - 20]
    assert kept_old[:3] == [0, 4, 8]  # the first pass, one per metre
    assert np.array_equal(store.get(8), cloud * 8)


def test_bad_use() -> None:
    store = KeyframeClouds(keep_recent=2, spacing_m=1.0)
    with pytest.raises(InvalidInput, match="key order"):
        store.add(1, np.zeros((1, 3)), np.zeros((2, 3)))
    store.add(0, np.zeros((1, 3)), np.zeros((1, 3)))
    with pytest.raises(InvalidInput, match="no stored cloud"):
        store.get(5)
    with pytest.raises(InvalidInput):
        KeyframeClouds(keep_recent=0, spacing_m=1.0)
