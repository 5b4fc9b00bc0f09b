import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.mission.columns import INITIAL_ROWS, Columns


def test_rows_grow_past_the_first_block_and_read_back() -> None:
    c = Columns({"t": ((), np.float64), "xyz": ((3,), np.float32), "i": ((), np.int64)})
    n = 2 * INITIAL_ROWS + 5
    for k in range(n):
        c.append(t=0.1 * k, xyz=(k, -k, 2 * k), i=-k)
    assert len(c) == n and c.capacity == 4 * INITIAL_ROWS
    assert c.view("t")[-1] == pytest.approx(0.1 * (n - 1))
    assert c.view("xyz").dtype == np.float32 and c.view("xyz")[9].tolist() == [9, -9, 18]
    assert c.last("i") == -(n - 1)
    with pytest.raises(ValueError):
        c.view("t")[0] = 5.0  # read-only


def test_bad_rows() -> None:
    c = Columns({"t": ((), np.float64)})
    with pytest.raises(IndexError):
        c.last("t")
    with pytest.raises(InvalidInput, match="exactly the fields"):
        c.append(t=1.0, extra=2.0)
    with pytest.raises(InvalidInput):
        Columns({})
