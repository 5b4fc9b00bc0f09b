"""The message codec: a dataclass and its wire form round-trip; bad input names its field."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.path import Mode, PathPose, PlannedPath
from server.autonomy.transforms import Pose
from server.mission.wire import WireMessage, from_wire, message_fields, to_wire


class Colour(str, Enum):  # noqa: UP042 (as the engine's enums)
    RED = "red"


@dataclass
class Inner(WireMessage):
    a: int
    b: float | None = None


@dataclass
class Outer(WireMessage):
    name: str
    pose: Pose
    colour: Colour
    items: list[Inner]
    path: PlannedPath | None = None
    tags: dict[str, float] = field(default_factory=dict)
    flag: bool = False


def _path() -> PlannedPath:
    pp = PathPose(Pose(1.0, 2.0, 0.7), Mode.ACTIVE, 0.5, math.inf, np.zeros((4, 3)))
    return PlannedPath([pp], "exact", "abitstar", 1.5, 1.0, 0.1, 0.2, {"settles": 3}, [(0.1, 1.5)])


def test_round_trip_through_the_wire_form() -> None:
    msg = Outer("m", Pose(1.0, 2.0, 3.0, 0.0, 1.0, 0.0, 0.0), Colour.RED,
                [Inner(1), Inner(2, 0.5)], _path(), {"k": 2.0}, True)
    wire = msg.to_dict()
    assert wire["pose"] == {"x": 1.0, "y": 2.0, "z": 3.0, "qw": 0.0, "qx": 1.0, "qy": 0.0,
                            "qz": 0.0}
    assert wire["colour"] == "red" and wire["items"] == [{"a": 1, "b": None}, {"a": 2, "b": 0.5}]
    assert wire["path"] == msg.path.to_dict()  # a type with its own codec keeps it
    back = Outer.from_dict(wire)
    assert back.colour is Colour.RED and back.items == msg.items and back.pose == msg.pose
    assert back.path is not None and back.path.to_dict() == msg.path.to_dict()
    assert to_wire(back) == wire
    assert list(message_fields(Outer)) == ["name", "pose", "colour", "items", "path", "tags",
                                           "flag"]


def test_defaults_and_null_floats() -> None:
    back = from_wire(Outer, {"name": "m", "pose": {"x": 0, "y": 0, "z": 0}, "colour": "red",
                             "items": [{"a": 3, "b": None}]})
    assert back.path is None and back.tags == {} and back.flag is False
    assert back.items[0].b is None  # float | None keeps its null
    # A plain float field that JSON sent as null (json_safe's NaN) comes back as NaN.

    @dataclass
    class F(WireMessage):
        v: float

    assert math.isnan(F.from_dict({"v": None}).v) and F.from_dict({"v": 2}).v == 2.0


@pytest.mark.parametrize(("bad", "words"), [
    ({"name": "m", "pose": {"x": 0, "y": 0, "z": 0}, "colour": "red"}, "lacks 'items'"),
    ({"name": 3, "pose": {"x": 0, "y": 0, "z": 0}, "colour": "red", "items": []}, "Outer.name"),
    ({"name": "m", "pose": {"x": 0}, "colour": "red", "items": []}, "Outer.pose"),
    ({"name": "m", "pose": {"x": 0, "y": 0, "z": 0}, "colour": "blue", "items": []},
     "Outer.colour must be one of ['red']"),
    ({"name": "m", "pose": {"x": 0, "y": 0, "z": 0}, "colour": "red", "items": [{"a": 1.5}]},
     "Outer.items[0].a must be an integer"),
    ({"name": "m", "pose": {"x": 0, "y": 0, "z": 0}, "colour": "red", "items": [], "typo": 1},
     "unknown keys ['typo']"),
    ([1, 2], "must be an object"),
])
def test_bad_input_names_the_field(bad: object, words: str) -> None:
    with pytest.raises(InvalidInput, match=words.replace("[", r"\[").replace("]", r"\]")):
        Outer.from_dict(bad)
