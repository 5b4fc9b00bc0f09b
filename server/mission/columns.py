"""Growable column storage: one preallocated numpy array per field, doubled when full.

A mission records a row per control tick (20 Hz, hours long); rows as Python lists of small
arrays and Pose objects cost about 1 KB each, this about the bytes of the numbers.
"""

from __future__ import annotations

import numpy as np

from server.autonomy.errors import InvalidInput

INITIAL_ROWS = 4096


class Columns:
    """Fixed fields, appended row by row; ``view(name)`` is the filled part (no copy).

    Args:
        fields: name -> (row shape, dtype), e.g. ``{"t_s": ((), np.float64)}``.
    """

    def __init__(self, fields: dict[str, tuple[tuple[int, ...], type]]) -> None:
        if not fields:
            raise InvalidInput("Columns needs at least one field")
        self._shapes = {k: tuple(v[0]) for k, v in fields.items()}
        self._data: dict[str, np.ndarray] = {k: np.empty((INITIAL_ROWS, *shape), dtype=fields[k][1])
                      for k, shape in self._shapes.items()}
        self._n = 0

    def __len__(self) -> int:
        return self._n

    @property
    def capacity(self) -> int:
        return len(next(iter(self._data.values())))

    def append(self, **row: object) -> None:
        """Add one row; every field must be given."""
        if row.keys() != self._data.keys():
            raise InvalidInput(f"a row needs exactly the fields {sorted(self._data)}, "
                               f"got {sorted(row)}")
        if self._n == self.capacity:
            for k, a in self._data.items():
                grown = np.empty((2 * len(a), *a.shape[1:]), dtype=a.dtype)
                grown[: self._n] = a
                self._data[k] = grown
        for k, v in row.items():
            self._data[k][self._n] = v
        self._n += 1

    def view(self, name: str) -> np.ndarray:
        """The filled rows of a field (a read-only view)."""
        v = self._data[name][: self._n]
        v.flags.writeable = False
        return v

    def last(self, name: str) -> np.ndarray:
        """The newest row of a field (IndexError when empty)."""
        if self._n == 0:
            raise IndexError("no rows yet")
        return self._data[name][self._n - 1]
