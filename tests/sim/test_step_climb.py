"""The step a wheel climbs in each mode (RoverSpec.step_climb_*_m), measured in the simulator.

The planner refuses faces taller than these (server/autonomy/wheel_climb.py), so they must be
what the simulated rover really climbs: a vertical step on the sites' 5 cm mesh, met head-on
at the nominal speed. All four wheels must end on top; 5 cm more stalls the rear wheels.
"""

from __future__ import annotations

import pytest

from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
from server.sim.drive import run_drive
from tests.sim.meshes import make_site, step

RES_M = 0.05  # the generated sites' heightfield spacing
STEP_X_M = 6.0


def _climb(mode: str, height_m: float) -> list[float]:
    """Final wheel-contact heights (m) after driving head-on at a step of ``height_m``."""
    site = make_site(step(12.0, RES_M, STEP_X_M, height_m), RES_M)
    start = (STEP_X_M - 1.8, 5.0, 0.0)  # front wheels 1.25 m from the face
    res = run_drive(site, mode, 32.0, SPEC.drive_speed_nominal_mps, start=start, seed=0,
                    stop_on_failure=True)
    return [float(z) for z in res.final_contacts_z]


@pytest.mark.parametrize(("mode", "height_m"), [("passive", SPEC.step_climb_passive_m),
                                                ("active", SPEC.step_climb_active_m)])
def test_the_rover_climbs_its_step_and_stalls_5_cm_higher(mode: str, height_m: float) -> None:
    up = _climb(mode, height_m)
    assert min(up) > height_m - 0.02, up  # all four wheels on top
    stalled = _climb(mode, height_m + 0.05)
    assert min(stalled) < 0.05, stalled  # the rear wheels are still at the foot
