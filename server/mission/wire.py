"""The wire form of the mission's message dataclasses: one small codec, no per-field code.

A message is a dataclass on ``WireMessage`` whose fields are JSON scalars (float, int, str, bool), enums (sent
as their value), ``X | None``, ``list[X]``, ``dict[str, X]``, nested message dataclasses,
or a type with its own ``to_dict`` / ``from_dict`` (Pose, PlannedPath). ``to_wire`` gives
the JSON-ready dict; ``from_wire`` rebuilds the dataclass from it and raises ``InvalidInput``
naming the field when a key is missing or of the wrong type. A float the JSON layer sent as
null (``json_safe`` turns NaN and inf into null) comes back as NaN in a ``float`` field.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from enum import Enum
from functools import cache
from typing import Any, Self, TypeVar, Union

from server.autonomy.errors import InvalidInput

T = TypeVar("T")


class WireMessage:
    """Base of the message dataclasses: ``to_dict`` / ``from_dict`` through this codec."""

    def to_dict(self) -> dict[str, Any]:
        """The JSON-ready dict (the one wire form of this message)."""
        return {f.name: to_wire(getattr(self, f.name))
                for f in dataclasses.fields(self)}  # type: ignore[arg-type]

    @classmethod
    def from_dict(cls, data: Any) -> Self:
        """Rebuild from ``to_dict``'s form; InvalidInput names a missing or mistyped field."""
        return from_wire(cls, data)


def to_wire(obj: Any) -> Any:
    """The JSON-ready form of a message (or of one field's value)."""
    if isinstance(obj, Enum):
        return obj.value
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        if _has_own_codec(type(obj)):
            return obj.to_dict()  # type: ignore[attr-defined]
        return {f.name: to_wire(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, list | tuple):
        return [to_wire(v) for v in obj]
    if isinstance(obj, dict):
        return {str(k): to_wire(v) for k, v in obj.items()}
    return obj


def from_wire(cls: type[T], data: Any, where: str = "") -> T:
    """Rebuild message ``cls`` from its wire form (extra keys are an error, like a typo)."""
    return typing.cast(T, _decode(cls, data, where or cls.__name__))


def message_fields(cls: type) -> dict[str, Any]:
    """A message's field names and resolved types, in order (for schema checks)."""
    return dict(_hints(cls))


@cache
def _hints(cls: type) -> tuple[tuple[str, Any], ...]:
    hints = typing.get_type_hints(cls)
    return tuple((f.name, hints[f.name]) for f in dataclasses.fields(cls))


def _has_own_codec(cls: type) -> bool:
    """A type that brings its own to_dict / from_dict (Pose, PlannedPath), not a message."""
    return callable(getattr(cls, "to_dict", None)) and callable(getattr(cls, "from_dict", None)) \
        and not issubclass(cls, WireMessage)


def _decode(tp: Any, v: Any, where: str) -> Any:
    origin = typing.get_origin(tp)
    if origin in (Union, types.UnionType):
        args = typing.get_args(tp)
        if v is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        if len(inner) == 1:
            return _decode(inner[0], v, where)
        raise TypeError(f"{where}: unions other than X | None are not wire types")
    if origin is typing.Literal:
        if v not in typing.get_args(tp):
            raise InvalidInput(f"{where} must be one of {typing.get_args(tp)}, got {v!r}")
        return v
    if origin in (list, tuple):
        if not isinstance(v, list | tuple):
            raise InvalidInput(f"{where} must be a list, got {type(v).__name__}")
        (item,) = typing.get_args(tp)[:1] or (Any,)
        out = [_decode(item, x, f"{where}[{i}]") for i, x in enumerate(v)]
        return out if origin is list else tuple(out)
    if origin is dict:
        if not isinstance(v, dict):
            raise InvalidInput(f"{where} must be an object, got {type(v).__name__}")
        _, item = typing.get_args(tp) or (str, Any)
        return {str(k): _decode(item, x, f"{where}.{k}") for k, x in v.items()}
    if tp is Any:
        return v
    if isinstance(tp, type) and issubclass(tp, Enum):
        try:
            return tp(v)
        except ValueError:
            raise InvalidInput(f"{where} must be one of {[e.value for e in tp]}, got {v!r}") from None
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        if not isinstance(v, dict):
            raise InvalidInput(f"{where} must be an object, got {type(v).__name__}")
        if _has_own_codec(tp):
            try:
                return tp.from_dict(v)  # type: ignore[attr-defined]
            except (KeyError, TypeError, ValueError) as exc:
                raise InvalidInput(f"{where} is not a valid {tp.__name__}: {exc}") from None
        hints = _hints(tp)
        extra = set(v) - {name for name, _ in hints}
        if extra:
            raise InvalidInput(f"{where} has unknown keys {sorted(extra)}")
        kwargs = {}
        for name, ftp in hints:
            if name in v:
                kwargs[name] = _decode(ftp, v[name], f"{where}.{name}")
            elif not _has_default(tp, name):
                raise InvalidInput(f"{where} lacks {name!r}")
        return tp(**kwargs)
    if tp is float:
        if v is None:
            return math.nan  # NaN / inf travel as null
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise InvalidInput(f"{where} must be a number, got {v!r}")
        return float(v)
    if tp is int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise InvalidInput(f"{where} must be an integer, got {v!r}")
        return v
    if tp is bool or tp is str:
        if not isinstance(v, tp):
            raise InvalidInput(f"{where} must be a {tp.__name__}, got {v!r}")
        return v
    raise TypeError(f"{where}: {tp!r} is not a wire type")


def _has_default(cls: type, name: str) -> bool:
    f = next(f for f in dataclasses.fields(cls) if f.name == name)
    return f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
