"""The panel's plan line: each plan of the running mission with its reason, re-plans marked."""

from server.console._panel import plans_line


def test_plans_line_marks_replans_and_keeps_the_last_five() -> None:
    assert plans_line([]) == "plans: none yet"
    events = [{"t_s": 0.0, "reason": "approved"}, {"t_s": 12.5, "reason": "off_path"}]
    assert plans_line(events) == "plans: approved 0.0 s, **re-plan: off_path** 12.5 s"
    many = [{"t_s": float(i), "reason": "next_goal"} for i in range(7)]
    line = plans_line(many)
    assert line.count("next_goal") == 5 and line.endswith("(+2 earlier)")
