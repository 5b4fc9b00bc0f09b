"""Navigator logic on a kinematic unicycle rover (a RoverIO) with a snag zone.

The rover, the twist-passing mobility, the truth localizer and the straight-line planner
here are minimal real implementations of the navigator's protocols, so the mission logic
(goal order, recovery, keep-outs, bounded retries, cancel) is tested without physics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput, PlanningFailed
from server.autonomy.navigator import TICK_STATES, Navigator, NavigatorParams, NavPhase
from server.autonomy.path import Mode, PathPose, PlannedPath
from server.autonomy.recovery import RecoveryParams
from server.autonomy.rover_io import JointCommand, SensorFrame
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.transforms import Pose


@dataclass
class Event:
    kind: str
    t_s: float
    x: float
    y: float
    detail: dict = field(default_factory=dict)


class UnicycleRover:
    """Kinematic rover: JointCommand.wheel_speeds_rad_s[:2] carries (vx, wz) here."""

    def __init__(self, snag_zones=(), collapse_zones=()):
        self.x = self.y = self.yaw = 0.0
        self.t = 0.0
        self.vx = self.wz = 0.0
        self.snag_zones = list(snag_zones)  # (x, y, r): forward motion blocked inside
        self.collapse_zones = list(collapse_zones)
        self.snagged = False
        self.collapsed = False

    def read(self) -> SensorFrame:
        return SensorFrame(t_s=self.t)

    def command(self, cmd: JointCommand) -> None:
        self.vx, self.wz = float(cmd.wheel_speeds_rad_s[0]), float(cmd.wheel_speeds_rad_s[1])

    def step(self, dt: float) -> None:
        self.yaw += self.wz * dt
        nx = self.x + self.vx * math.cos(self.yaw) * dt
        ny = self.y + self.vx * math.sin(self.yaw) * dt
        blocked = any(math.hypot(nx - zx, ny - zy) < r for zx, zy, r in self.snag_zones)
        if blocked and self.vx > 0:
            self.snagged = True
        else:
            self.x, self.y = nx, ny
        if any(math.hypot(self.x - zx, self.y - zy) < r for zx, zy, r in self.collapse_zones):
            self.collapsed = True
        self.t += dt

    def pose(self) -> Pose:
        return Pose.from_xyz_rpy(self.x, self.y, 0.75, 0.0, 0.0, self.yaw)


@dataclass
class State:
    world_from_rover: Pose
    health: str = "ok"


class Truth:
    def __init__(self, rover: UnicycleRover):
        self.rover = rover

    def update(self, frame: SensorFrame) -> State:
        return State(self.rover.pose())

    def local_map(self):
        return None


class TwistMobility:
    def update(self, frame, vx_mps, wz_rad_s, mode, body_z_window=None, dt=0.05):
        return JointCommand(wheel_speeds_rad_s=np.array([vx_mps, wz_rad_s, 0.0, 0.0]))


class Monitor:
    def __init__(self, rover: UnicycleRover):
        self.rover = rover
        self.reported = False

    def update(self, frame, odom_pose, commanded_vx_mps=None, commanded_wz_rad_s=0.0, mode=None,
               mapped_contact_z=None):
        out = []
        if self.rover.snagged and not self.reported:
            out.append(Event("hub_snag", self.rover.t, self.rover.x, self.rover.y))
            self.reported = True
        if not self.rover.snagged:
            self.reported = False
        self.rover.snagged = False
        if self.rover.collapsed:
            out.append(Event("collapse", self.rover.t, self.rover.x, self.rover.y))
            self.rover.collapsed = False
        return out


def straight_plan(respect_keep_outs: bool = True):
    """Straight line start->goal; detours 1.5 m sideways around a keep-out near the line."""
    calls = []

    def plan(tmap, start, goal, keep_outs):
        calls.append(tuple(keep_outs))
        a, b = np.array(start[:2]), np.array(goal)
        pts = [a, b]
        for k in keep_outs if respect_keep_outs else ():
            c = np.array([k.x, k.y])
            u = (b - a) / np.linalg.norm(b - a)
            t = float(np.clip((c - a) @ u, 0, np.linalg.norm(b - a)))
            if np.linalg.norm(a + t * u - c) < 1.0:
                side = np.array([-u[1], u[0]])
                pts = [a, c - 1.0 * u + 1.5 * side, c + 1.0 * u + 1.5 * side, b]
        dense = []
        for p0, p1 in zip(pts[:-1], pts[1:], strict=True):
            n = max(2, int(np.linalg.norm(p1 - p0) / 0.2) + 1)
            dense += list(np.linspace(p0, p1, n))[: -1]
        dense.append(pts[-1])
        poses = [PathPose(Pose(float(x), float(y), 0.75), Mode.PASSIVE, 0.6, 0.9,
                          np.zeros((4, 3))) for x, y in dense]
        return PlannedPath(poses, "exact", "straight", 0.0, 0.0, 0.01, 0.01)

    return plan, calls


def run(nav: Navigator, t_max: float = 2000.0):
    ticks = []
    while nav.status is None and nav.rover.t < t_max:
        ticks.append(nav.step())
    return ticks


def make(rover, plan, **kw):
    return Navigator(DEFAULT_SPEC, rover, Truth(rover), plan, TwistMobility(), kw.pop("goals"),
                     global_map=object(), failure_monitor=Monitor(rover),
                     params=NavigatorParams(**kw))


def test_goals_in_order_complete() -> None:
    rover = UnicycleRover()
    plan, calls = straight_plan()
    nav = make(rover, plan, goals=[(3.0, 0.0), (3.0, 2.0)])
    ticks = run(nav)
    assert nav.status == "completed" and nav.failures == 0 and nav.events == []
    assert len(nav.plans) == 2 and len(calls) == 2
    assert math.hypot(rover.x - 3.0, rover.y - 2.0) <= 0.35
    goal_seq = [t.goal_index for t in ticks]
    assert goal_seq == sorted(goal_seq)  # goals visited in order
    assert {"steer", "drive"} <= {t.phase for t in ticks}


def test_snag_with_recovery_backs_away_marks_keep_out_and_completes() -> None:
    rover = UnicycleRover(snag_zones=[(3.0, 0.0, 0.3)])
    plan, calls = straight_plan()
    nav = make(rover, plan, goals=[(6.0, 0.0)])
    ticks = run(nav)
    assert nav.status == "completed", nav.message
    assert nav.recoveries == 1 and nav.failures == 0 and len(nav.events) == 1
    assert len(nav.keep_outs) == 1 and nav.keep_outs[0].kind == "hub_snag"
    assert calls[-1] == tuple(nav.keep_outs)  # the replan saw the keep-out
    phases = [t.phase for t in ticks]
    i = phases.index("stop")
    assert "backing" in phases[i:]
    # While stopped the twist is zero; while backing the rover reverses.
    assert all(t.vx_mps == 0.0 for t in ticks if t.phase == "stop")
    assert min(t.vx_mps for t in ticks if t.phase == "backing") < 0.0
    snag_x = nav.events[0].x
    assert min(t.estimate.x for t in ticks[i:] if t.phase == "backing") < snag_x - 0.5


def test_phases_are_an_enum_and_a_recovery_is_one_episode() -> None:
    rover = UnicycleRover(snag_zones=[(3.0, 0.0, 0.3)])
    plan, _ = straight_plan()
    nav = make(rover, plan, goals=[(6.0, 0.0)])
    assert nav.phase is NavPhase.PLAN and nav.episode is None
    ticks, episodes = [], []
    while nav.status is None and rover.t < 2000.0:
        ticks.append(nav.step())
        assert isinstance(nav.phase, NavPhase)
        if nav.phase in (NavPhase.STOP, NavPhase.BACKING):
            episodes.append(nav.episode)
    assert nav.phase is NavPhase.DONE and nav.status == "completed"
    # One episode from the snag to the replan after it, then none.
    assert len({id(e) for e in episodes}) == 1 and episodes[0].kind == "hub_snag"
    assert episodes[0].backaway is not None and nav.episode is None and nav.recoveries == 1
    phases = [t.phase for t in ticks]
    assert set(phases) <= set(TICK_STATES) and "track" not in phases
    # Planning and tracking share the first tick; the tick that ends the stop backs no further.
    assert ticks[0].new_plan is not None and phases[0] == "drive" and ticks[0].vx_mps > 0.0
    j = phases.index("backing")
    assert phases[j - 1] == "stop" and ticks[j].vx_mps == 0.0 and ticks[j + 1].vx_mps < 0.0


def test_snag_without_recovery_is_a_disengagement() -> None:
    rover = UnicycleRover(snag_zones=[(3.0, 0.0, 0.3)])
    plan, _ = straight_plan()
    nav = make(rover, plan, goals=[(6.0, 0.0)], recovery=RecoveryParams(enabled=False))
    ticks = run(nav)
    assert nav.status == "failed" and nav.failure_class == "hub_snag"
    assert nav.failures == 1 and nav.recoveries == 0 and "recovery off" in nav.message
    assert ticks[-1].vx_mps == 0.0 and ticks[-1].wz_rad_s == 0.0


def test_bounded_retries_end_in_failure() -> None:
    rover = UnicycleRover(snag_zones=[(3.0, 0.0, 0.3)])
    plan, calls = straight_plan(respect_keep_outs=False)  # keeps driving into the snag
    nav = make(rover, plan, goals=[(6.0, 0.0)], recovery=RecoveryParams(max_recoveries=2))
    run(nav)
    assert nav.status == "failed" and nav.failure_class == "hub_snag"
    assert nav.recoveries == 2 and len(nav.events) == 3 and nav.failures == 1
    assert "exhausted" in nav.message and len(calls) == 3


def test_a_collapse_is_backed_out_of_with_recovery_and_ends_the_trial_without() -> None:
    # With recovery the rover backs out along its track, marks the hole and plans round it
    # (false collapses must not end a traverse either); without, it is a disengagement.
    rover = UnicycleRover(collapse_zones=[(2.0, 0.0, 0.2)])
    plan, _ = straight_plan()
    nav = make(rover, plan, goals=[(6.0, 0.0)])
    run(nav)
    assert nav.status == "completed", nav.message
    assert nav.recoveries == 1 and nav.keep_outs[0].kind == "collapse"
    rover = UnicycleRover(collapse_zones=[(2.0, 0.0, 0.2)])
    nav = make(rover, plan, goals=[(6.0, 0.0)], recovery=RecoveryParams(enabled=False))
    run(nav)
    assert nav.status == "failed" and nav.failure_class == "collapse" and nav.recoveries == 0


def test_planning_failure_fails_the_trial() -> None:
    rover = UnicycleRover()

    attempts = []

    def plan(tmap, start, goal, keep_outs):
        attempts.append(start)
        raise PlanningFailed("no path within 1 s")

    nav = make(rover, plan, goals=[(6.0, 0.0)])
    run(nav)
    assert nav.status == "failed" and nav.failure_class == "planning"
    assert len(attempts) == 3  # bounded retries, rover standing still
    assert "PlanningFailed" in nav.message


def test_cancel_leaves_rover_stopped() -> None:
    rover = UnicycleRover()
    plan, _ = straight_plan()
    nav = make(rover, plan, goals=[(6.0, 0.0)])
    for _ in range(200):
        nav.step()
    assert rover.vx > 0
    nav.cancel()
    nav.stop_rover(0.2)
    x = rover.x
    nav.step()
    assert nav.status == "cancelled" and rover.vx == 0.0 and rover.x == x


def test_bad_configuration() -> None:
    rover = UnicycleRover()
    plan, _ = straight_plan()
    with pytest.raises(InvalidInput, match="at least one goal"):
        make(rover, plan, goals=[])
    with pytest.raises(InvalidInput, match="global_map"):
        Navigator(DEFAULT_SPEC, rover, Truth(rover), plan, TwistMobility(), [(1.0, 1.0)])
    with pytest.raises(InvalidInput, match="map_kind"):
        make(rover, plan, goals=[(1.0, 1.0)], map_kind="both")
    with pytest.raises(InvalidInput, match="arrival_radius_m .* must not exceed goal_tolerance_m"):
        make(rover, plan, goals=[(1.0, 1.0)], arrival_radius_m=0.5)
    with pytest.raises(InvalidInput, match="arrival_radius_m must be finite"):
        make(rover, plan, goals=[(1.0, 1.0)], arrival_radius_m=0.0)


def test_the_last_goal_is_driven_to_the_arrival_radius_not_the_tolerance_edge() -> None:
    # Arriving at the tolerance's edge (0.35 m) left the true pose's verdict to a centimetre
    # of localization error; the navigator stops at arrival_radius_m (0.20 m) instead.
    rover = UnicycleRover()
    plan, _ = straight_plan()
    nav = make(rover, plan, goals=[(3.0, 0.0)])
    run(nav)
    assert nav.status == "completed"
    assert 0.15 <= math.hypot(rover.x - 3.0, rover.y) <= 0.2001


class FlakyTruth(Truth):
    """Reports 'lost' until lost_until_s, then the truth."""

    def __init__(self, rover: UnicycleRover, lost_until_s: float):
        super().__init__(rover)
        self.lost_until_s = lost_until_s

    def update(self, frame: SensorFrame) -> State:
        if frame.t_s < self.lost_until_s:
            return State(Pose(0.0, 0.0, 0.75), health="lost")
        return State(self.rover.pose())


def test_holds_still_while_localization_is_lost_then_drives() -> None:
    rover = UnicycleRover()
    plan, _ = straight_plan()
    nav = Navigator(DEFAULT_SPEC, rover, FlakyTruth(rover, 3.0), plan, TwistMobility(),
                    [(2.0, 0.0)], global_map=object(), failure_monitor=Monitor(rover))
    ticks = run(nav)
    lost = [t for t in ticks if t.phase == "localizing"]
    assert 60 <= len(lost) <= 61 and all(t.vx_mps == 0.0 and t.wz_rad_s == 0.0 for t in lost)
    assert nav.status == "completed"


def test_lost_too_long_fails() -> None:
    rover = UnicycleRover()
    plan, _ = straight_plan()
    nav = Navigator(DEFAULT_SPEC, rover, FlakyTruth(rover, 1e9), plan, TwistMobility(),
                    [(2.0, 0.0)], global_map=object(), failure_monitor=Monitor(rover),
                    params=NavigatorParams(lost_timeout_s=2.0))
    run(nav)
    assert nav.status == "failed" and nav.failure_class == "localization_lost"
    assert rover.x == 0.0 and 1.9 <= rover.t <= 2.2


class StandstillSnagMonitor(Monitor):
    """Reports a hub snag at t = 0.5 s, while the rover is still waiting to localize."""

    def update(self, frame, odom_pose, commanded_vx_mps=None, commanded_wz_rad_s=0.0, mode=None,
               mapped_contact_z=None):
        if abs(frame.t_s - 0.5) < 1e-6 + 0.025:
            return [Event("hub_snag", frame.t_s, 0.0, 0.0)]
        return []


def test_stall_events_while_standing_still_are_ignored() -> None:
    rover = UnicycleRover()
    plan, _ = straight_plan()
    nav = Navigator(DEFAULT_SPEC, rover, FlakyTruth(rover, 2.0), plan, TwistMobility(),
                    [(2.0, 0.0)], global_map=object(), failure_monitor=StandstillSnagMonitor(rover))
    run(nav)
    assert nav.status == "completed" and nav.recoveries == 0 and len(nav.events) == 1


class GrowingMapTruth(Truth):
    """Truth pose; the local map is a flat plane seen up to 3 m ahead of the rover."""

    def __init__(self, rover: UnicycleRover):
        super().__init__(rover)
        import copy

        from server.autonomy.terrain_map import TerrainMap

        self._copy = copy.copy
        self._full = TerrainMap.from_heightfield(np.zeros((201, 61)), 0.05, (-0.5, -1.5))
        self.calls = 0

    def local_map(self):
        from server.autonomy.terrain_map import UNOBSERVED

        self.calls += 1
        m = self._copy(self._full)
        m.state = m.state.copy()
        seen_to = self.rover.x + 3.0
        m.state[int((seen_to + 0.5) / 0.05):] = UNOBSERVED
        return m


def test_local_only_plans_to_subgoals_and_replans_as_the_map_grows() -> None:
    rover = UnicycleRover()
    plan, calls = straight_plan()
    loc = GrowingMapTruth(rover)
    nav = Navigator(DEFAULT_SPEC, rover, loc, plan, TwistMobility(), [(8.0, 0.0)],
                    failure_monitor=Monitor(rover), params=NavigatorParams(map_kind="local"))
    run(nav)
    assert nav.status == "completed", nav.message
    # Sub-goals lie inside the seen part (<= 3 m ahead minus the clear radius), so the
    # 8 m goal takes several plans; the last one goes to the goal itself.
    assert len(calls) >= 3 and len(nav.plans) == len(calls)
    ends = [p.poses[-1].pose.x for p in nav.plans]
    assert ends[0] <= 3.0 and ends[-1] == pytest.approx(8.0)
    assert all(b > a for a, b in zip(ends[:-1], ends[1:], strict=True))


def test_a_plan_starting_away_from_the_rover_is_driven_to_not_replanned() -> None:
    """A path may start at the nearest settleable pose, here 2 m from the rover (more than
    off_path_replan_m): the rover drives to it and on, with no replan on the way."""
    rover = UnicycleRover()
    straight, calls = straight_plan()

    def offset_plan(tmap, start, goal, keep_outs):
        return straight(tmap, (start[0], start[1] + 2.0, start[2]), goal, keep_outs)

    nav = make(rover, offset_plan, goals=[(4.0, 2.0)], off_path_replan_m=1.0)
    run(nav, t_max=400.0)
    assert nav.status == "completed"
    assert len(calls) == 1 and len(nav.plans) == 1
    assert math.hypot(rover.x - 4.0, rover.y - 2.0) <= 0.35


def test_leaving_the_path_after_reaching_it_still_replans() -> None:
    rover = UnicycleRover()
    plan, calls = straight_plan()
    nav = make(rover, plan, goals=[(6.0, 0.0)], off_path_replan_m=1.0)
    for _ in range(200):  # drive onto the path
        nav.step()
    assert len(calls) == 1 and nav.status is None
    rover.y += 1.5  # pushed sideways off the path
    nav.step()
    nav.step()
    assert len(calls) == 2


@dataclass
class WheelEvent(Event):
    wheel: int = -1


class WheelMonitor(Monitor):
    """Reports the snag on one wheel and records the map heights it is given."""

    def __init__(self, rover: UnicycleRover, wheel: int):
        super().__init__(rover)
        self.wheel = wheel
        self.mapped: list[np.ndarray | None] = []

    def update(self, frame, odom_pose, commanded_vx_mps=None, commanded_wz_rad_s=0.0, mode=None,
               mapped_contact_z=None):
        self.mapped.append(mapped_contact_z)
        return [WheelEvent(e.kind, e.t_s, e.x, e.y, wheel=self.wheel)
                for e in super().update(frame, odom_pose)]


def test_the_keep_out_goes_at_the_offending_wheel_and_the_monitor_gets_the_map_there() -> None:
    from server.autonomy.terrain_map import TerrainMap

    rover = UnicycleRover(snag_zones=[(3.0, 0.0, 0.3)])
    plan, _ = straight_plan()
    # Flat ground at z = 0.2 over x in [-2, 8], y in [-2.5, 2.5].
    tmap = TerrainMap.from_heightfield(np.full((101, 51), 0.2), 0.1, origin_xy=(-2.0, -2.5))
    mon = WheelMonitor(rover, wheel=1)  # limb 2, front right
    nav = Navigator(DEFAULT_SPEC, rover, Truth(rover), plan, TwistMobility(), [(6.0, 0.0)],
                    global_map=tmap, failure_monitor=mon, params=NavigatorParams())
    ticks = run(nav)
    assert nav.status == "completed", nav.message
    ev, k = nav.events[0], nav.keep_outs[0]
    fx, fy = DEFAULT_SPEC.footprint_m[1]
    assert k.x == pytest.approx(ev.x + fx + DEFAULT_SPEC.wheel_radius_m, abs=0.02)
    assert k.y == pytest.approx(ev.y + fy, abs=0.02)
    # The map's ground at the wheels, on the path and off it (planning, backing), not the
    # planned contacts at the nearest path pose (z = 0 in straight_plan).
    phases = [t.phase for t in ticks]
    given = [(p, m) for p, m in zip(phases, mon.mapped[1:], strict=False) if m is not None]
    assert {"backing", "drive"} <= {p for p, _ in given}
    assert all(np.allclose(m, 0.2, atol=0.02) for _, m in given)


def test_no_path_after_a_back_off_backs_away_further_then_replans() -> None:
    # Old code: a failed replan after the back-off was retried from the same spot until
    # the plan-failure budget ended the trial. Now the rover backs off further first.
    rover = UnicycleRover(snag_zones=[(3.0, 0.0, 0.3)])
    straight, _ = straight_plan()
    starts = []

    def plan(tmap, start, goal, keep_outs):
        starts.append(start[0])
        if keep_outs and start[0] > 1.0:
            raise PlanningFailed("no path from here within 5 s")
        return straight(tmap, start, goal, keep_outs)

    nav = make(rover, plan, goals=[(6.0, 0.0)])
    ticks = run(nav)
    assert nav.status == "completed", nav.message
    assert nav.recoveries == 1 and len(nav.keep_outs) == 1
    assert len(starts) == 3 and starts[1] > 1.0 >= starts[2]
    assert starts[1] - starts[2] == pytest.approx(0.9 * RecoveryParams().backoff_m, abs=0.1)
    phases = [t.phase for t in ticks]
    runs = sum(1 for a, b in zip(phases[:-1], phases[1:], strict=True)
               if b == "backing" and a != "backing")
    assert runs == 2  # backed off twice
    # Out of further back-offs: the plan-failure budget ends the trial as before.
    rover = UnicycleRover(snag_zones=[(3.0, 0.0, 0.3)])
    nav = make(rover, plan, goals=[(6.0, 0.0)],
               recovery=RecoveryParams(max_extra_backoffs=0))
    run(nav)
    assert nav.status == "failed" and nav.failure_class == "hub_snag"


def test_each_plan_sees_keep_outs_clear_of_the_rover_while_they_keep_their_size() -> None:
    from server.autonomy.recovery import KeepOut

    rover = UnicycleRover()
    plan, calls = straight_plan()
    nav = make(rover, plan, goals=[(6.0, 0.0)])
    under = KeepOut(0.0, 0.0, 0.9, 1.0, "hub_snag")  # right under the rover's start
    ahead = KeepOut(3.0, 0.0, 0.5, 1.0, "hub_snag")
    nav.keep_outs = [under, ahead]
    run(nav)
    assert nav.status == "completed", nav.message
    assert calls[0] == (ahead,)  # the pillar under the wheels is dropped for this plan
    assert nav.keep_outs == [under, ahead]  # the stored ones are unchanged
