"""Hazard classes measured on the true terrain of synthetic sites with known features."""

from __future__ import annotations

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
from server.campaign.conservatism.hazards import hazard_map, motion_hazards
from server.sim.site import FragilePatch
from server.sim.sites.scenarios import flat_site, step_site, undercut_site


def test_flat_ground_is_flat_everywhere() -> None:
    hm = hazard_map(flat_site(6.0), SPEC)
    assert hm.fractions() == {"overhang": 0.0, "fragile": 0.0, "face": 0.0, "step": 0.0, "nodule": 0.0, "flat": 1.0}
    assert motion_hazards(hm, SPEC, (2.0, 3.0), (3.0, 3.0)).primary == "flat"


def test_a_tall_step_is_a_face_on_its_line_only() -> None:
    site = step_site(0.3, size_m=8.0)
    hm = hazard_map(site, SPEC)
    face = hm.mask("face")
    xs = np.flatnonzero(face.any(axis=1)) * site.resolution_m
    # the height range in the 4-node (0.15 m) window of a node holds the jump at 3.95 -> 4.0 m
    assert xs.min() == pytest.approx(3.95) and xs.max() == pytest.approx(4.05)
    assert face[:, 10:-10].all(axis=1).sum() == face.any(axis=1).sum()  # the whole line along y
    assert not hm.mask("step").any()
    assert motion_hazards(hm, SPEC, (2.5, 4.0), (3.5, 4.0)).primary == "face"  # front wheels reach x = 4.05
    assert motion_hazards(hm, SPEC, (1.0, 4.0), (2.0, 4.0)).primary == "flat"


def test_a_low_step_is_a_step_not_a_face() -> None:
    hm = hazard_map(step_site(0.07, size_m=8.0), SPEC)  # 7 cm: below tan(35 deg) * 0.15 m = 10.5 cm
    assert not hm.mask("face").any()
    assert hm.mask("step").any(axis=1).sum() == 2  # the nodes either side of the jump
    assert motion_hazards(hm, SPEC, (3.0, 4.0), (4.2, 4.0)).flags["step"]


def test_the_undercut_plate_and_a_fragile_patch() -> None:
    site = undercut_site(size_m=10.0)
    site.fragile = (FragilePatch(2.0, 2.0, 0.4, 300.0, 0.1),)
    hm = hazard_map(site, SPEC)
    over = hm.mask("overhang")
    edge_x, c = site.stats["edge_x_m"], site.size_m / 2
    res = site.resolution_m
    assert over[int(round(edge_x / res)) + 2, int(round(c / res))]  # under the plate's lip
    assert not over[int(round(1.0 / res)), int(round(c / res))]
    frag = hm.mask("fragile")
    assert frag[40, 40] and not frag[40, 52]  # (2.0, 2.0) inside; 0.6 m away outside r + wheel
    mh = motion_hazards(hm, SPEC, (edge_x - 1.5, c), (edge_x - 0.3, c))
    assert mh.primary == "overhang" and mh.flags["face"]  # the face below the lip is there too
    assert motion_hazards(hm, SPEC, (1.5, 2.0), (2.5, 2.0)).primary == "fragile"


def test_a_loaded_mesh_has_no_truth_grid() -> None:
    site = flat_site(6.0)
    site.heightfield_m = None
    with pytest.raises(InvalidInput, match="generated site"):
        hazard_map(site, SPEC)
    with pytest.raises(InvalidInput, match="unknown hazard class"):
        hazard_map(flat_site(6.0), SPEC).mask("crater")
