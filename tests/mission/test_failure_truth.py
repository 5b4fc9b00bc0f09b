from dataclasses import dataclass

from server.mission.failure_truth import STUCK_KINDS, StuckTruth, observed_kind


@dataclass
class _World:
    touching: bool

    def hub_touching(self) -> bool:
        return self.touching


def test_a_stuck_wheel_is_a_hub_snag_only_when_a_hub_touches() -> None:
    assert isinstance(_World(True), StuckTruth)
    for kind in sorted(STUCK_KINDS):
        assert observed_kind(kind, _World(True)) == "hub_snag"
        assert observed_kind(kind, _World(False)) == "overhang_stuck"


def test_other_kinds_and_worlds_without_truth_are_left_alone() -> None:
    assert observed_kind("collapse", _World(True)) is None
    assert observed_kind("no_progress", _World(False)) is None
    assert observed_kind("hub_snag", object()) is None
