"""The shared goal list: add, remove, reorder, clear, limits, versions."""

from __future__ import annotations

import math

import pytest

from server.api.goal_list import Goal, GoalList
from server.autonomy.errors import InvalidInput


def test_edit_operations_and_versions() -> None:
    gl = GoalList(max_goals=3)
    assert gl.add(Goal(1.0, 2.0)) == 1
    gl.add(Goal(3.0, 4.0, 0.5))
    gl.add(Goal(5.0, 6.0), index=0)
    goals, version = gl.snapshot()
    assert [g.x for g in goals] == [5.0, 1.0, 3.0] and version == 3
    gl.reorder([2, 0, 1])
    assert [g.x for g in gl.snapshot()[0]] == [3.0, 5.0, 1.0]
    gl.remove(1)
    assert [g.as_tuple() for g in gl.snapshot()[0]] == [(3.0, 4.0, 0.5), (1.0, 2.0)]
    assert gl.clear() == 6 and gl.snapshot()[0] == []


def test_bad_edits_raise_with_reason() -> None:
    gl = GoalList(max_goals=1)
    gl.add(Goal(1.0, 1.0))
    with pytest.raises(InvalidInput, match="full"):
        gl.add(Goal(2.0, 2.0))
    with pytest.raises(InvalidInput, match="no goal at index 4"):
        gl.remove(4)
    with pytest.raises(InvalidInput, match="permutation"):
        gl.reorder([0, 0])
    with pytest.raises(InvalidInput, match="NaN or infinite"):
        Goal(math.nan, 1.0)
    assert len(gl.snapshot()[0]) == 1  # nothing changed by the failed edits
