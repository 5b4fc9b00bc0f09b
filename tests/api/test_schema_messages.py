"""The API's pydantic models agree with the mission's message dataclasses (the source).

Field names, types and optionality of TelemetryModel are checked against Telemetry; the
planned path (a type with its own codec) round-trips through PlannedPathModel; a real
telemetry message validates as the model and comes back equal.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from enum import Enum

import numpy as np
import pytest
from pydantic import BaseModel

from server.api.schemas import (
    FailureReportModel,
    KeepOutModel,
    PlanEventModel,
    PlannedPathModel,
    PoseModel,
    TelemetryModel,
)
from server.api.store import wire
from server.autonomy.navigator_types import PlanReason
from server.autonomy.path import Mode, PathPose, PlannedPath
from server.autonomy.recovery import KeepOut
from server.autonomy.transforms import Pose
from server.mission.messages import FailureReport, PlanEvent, Telemetry
from server.mission.wire import message_fields

MODEL_OF: dict[type, type[BaseModel]] = {Pose: PoseModel, PlannedPath: PlannedPathModel,
                                         KeepOut: KeepOutModel}


def _split(tp: typing.Any) -> tuple[typing.Any, bool]:
    """(the type without None, whether None is allowed)."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        assert len(args) == 1, tp
        return args[0], True
    return tp, False


def _agree(msg_cls: type, model_cls: type[BaseModel]) -> list[str]:
    """What differs between a message dataclass and its pydantic model (empty: they agree)."""
    fields = message_fields(msg_cls)
    model = model_cls.model_fields
    bad = [f"{n}: only in {msg_cls.__name__}" for n in fields if n not in model]
    bad += [f"{n}: only in {model_cls.__name__}" for n in model if n not in fields]
    defaults = {f.name for f in dataclasses.fields(msg_cls)
                if f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING}
    for name, tp in fields.items():
        if name not in model:
            continue
        info = model[name]
        base, nullable = _split(tp)
        mbase, mnullable = _split(info.annotation)
        if typing.get_origin(base) is list and typing.get_origin(mbase) is list:
            (base,), (mbase,) = typing.get_args(base), typing.get_args(mbase)
        want = MODEL_OF.get(base, str if isinstance(base, type) and issubclass(base, Enum)
                            else base)
        if mbase != want:
            bad.append(f"{name}: {msg_cls.__name__} has {base}, the model {mbase}")
        # A float may travel as null (not finite); anything else is nullable on both or neither.
        if nullable != mnullable and not (base is float and mnullable):
            bad.append(f"{name}: nullable {nullable} in the message, {mnullable} in the model")
        if info.is_required() == (name in defaults):
            bad.append(f"{name}: required {name not in defaults} in the message, "
                       f"{info.is_required()} in the model")
    return bad


def _telemetry() -> Telemetry:
    return Telemetry(t_s=12.5, world_from_rover=Pose(1.0, 2.0, 0.8, 0.0, 0.0, 0.0, 1.0),
                     estimate=Pose(1.01, 2.0, 0.8), tracker_state="drive", waypoint_index=3,
                     goal_index=0, mode="active", speed_mps=0.2, distance_m=4.5,
                     energy_kj_per_m=6.1, failures=1, recoveries=1, localization_health="ok",
                     wheel4_contact_z_m=math.nan, wheel4_planned_z_m=None,
                     motor_current_max_a=10.0, motor_current_mean_a=2.5,
                     keep_outs=[KeepOut(3.0, 2.0, 0.4, 1.1, "hub_snag")])


def test_telemetry_model_matches_the_telemetry_message() -> None:
    assert _agree(Telemetry, TelemetryModel) == []
    assert _agree(KeepOut, KeepOutModel) == []


def test_the_event_models_match_the_event_messages() -> None:
    assert _agree(PlanEvent, PlanEventModel) == []
    assert _agree(FailureReport, FailureReportModel) == []
    event = PlanEvent.of(4.0, PlanReason.RECOVERY, 1, 2.5, math.nan)
    sent = wire(event)
    assert sent == {"kind": "plan", "t_s": 4.0, "reason": "recovery", "replan": True,
                    "goal_index": 1, "x": 2.5, "y": None}
    back = PlanEvent.from_dict(PlanEventModel.model_validate(sent).model_dump())
    assert back.reason is PlanReason.RECOVERY and back.replan and math.isnan(back.y)


def test_the_check_sees_a_drifted_model() -> None:
    class Drifted(BaseModel):  # every way a hand-kept copy goes wrong
        t_s: float | None = None  # optional where the message requires it
        world_from_rover: dict  # not the pose model
        tracker_state: str

    bad = _agree(Telemetry, Drifted)
    assert "estimate: only in Telemetry" in bad
    assert any(b.startswith("t_s: required True in the message") for b in bad)
    assert any(b.startswith("world_from_rover: Telemetry has") for b in bad)


def test_a_telemetry_message_validates_and_round_trips() -> None:
    tel = _telemetry()
    sent = wire(tel)
    assert sent["wheel4_contact_z_m"] is None  # NaN travels as null
    model = TelemetryModel.model_validate(sent)
    back = Telemetry.from_dict(model.model_dump())
    assert math.isnan(back.wheel4_contact_z_m)
    back.wheel4_contact_z_m = tel.wheel4_contact_z_m = 0.0
    assert back == tel
    with pytest.raises(ValueError):
        TelemetryModel.model_validate({**sent, "t_s": None})


def test_a_planned_path_round_trips_through_its_model() -> None:
    poses = [PathPose(Pose(float(k), 0.0, 0.7), Mode.ACTIVE if k else Mode.PASSIVE, 0.5,
                      math.inf, np.arange(12.0).reshape(4, 3)) for k in range(3)]
    path = PlannedPath(poses, "exact", "abitstar", 2.5, 2.0, 0.1, 0.3, {"settles": 4},
                       [(0.1, 3.0), (0.2, 2.5)])
    model = PlannedPathModel.model_validate(wire(path))
    back = PlannedPath.from_dict(model.model_dump())
    assert math.isnan(back.poses[1].body_z_max_m)  # inf travelled as null
    assert wire(back) == wire(path) and back.counters == path.counters
    assert back.history == path.history and [p.mode for p in back.poses] == path.modes()
