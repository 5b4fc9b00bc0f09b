"""The panel's plan line: each plan of the running mission with its reason, re-plans marked."""

from server.autonomy.navigator_types import PlanReason
from server.console._panel import plans_line
from server.mission.messages import PlanEvent


def test_plans_line_marks_replans_and_keeps_the_last_five() -> None:
    assert plans_line([]) == "plans: none yet"
    events = [PlanEvent.of(0.0, PlanReason.APPROVED, 0, 1.0, 2.0),
              PlanEvent.of(12.5, PlanReason.OFF_PATH, 0, 3.0, 2.0)]
    assert plans_line(events) == "plans: approved 0.0 s, **re-plan: off_path** 12.5 s"
    many = [PlanEvent.of(float(i), PlanReason.NEXT_GOAL, i, 0.0, 0.0) for i in range(7)]
    line = plans_line(many)
    assert line.count("next_goal") == 5 and line.endswith("(+2 earlier)")
