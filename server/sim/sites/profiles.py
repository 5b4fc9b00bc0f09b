"""Parameters of the paper's three site types (IV, Fig. 4) and the mission/fragile-crust rules.

Site 1 benign: low-relief crust, sparse nodules up to ~0.15 m.
Site 2 rough: dense nodules and pinnacles of 0.2-0.6 m, cracked crust plates with raised rims.
Site 3 ridges: ridges of 0.3-0.8 m with vertical faces and undercut plates (3-D overhangs).
"""

from __future__ import annotations

from dataclasses import dataclass

from server.sim.sites.crust import CrustParams
from server.sim.sites.nodules import NoduleParams
from server.sim.sites.ridges import RidgeParams


@dataclass(frozen=True)
class SlabParams:
    """Undercut-plate parameters (metres).

    Attributes:
        per_ridge: Mean plates per ridge.
        clearance_m: (min, max) gap between the highest ground under the plate and its underside;
            between the wheel radius and diameter so a wheel gets under the edge and jams.
        thickness_m: (min, max) plate thickness.
        length_m: (min, max) plate length along the ridge face.
        protrusion_m: (min, max) how far the plate stands out from the face.
    """

    per_ridge: float = 0.6
    clearance_m: tuple[float, float] = (0.15, 0.22)
    thickness_m: tuple[float, float] = (0.06, 0.12)
    length_m: tuple[float, float] = (0.7, 1.6)
    protrusion_m: tuple[float, float] = (0.3, 0.55)


@dataclass(frozen=True)
class SiteProfile:
    """Everything that makes one site type.

    Attributes:
        name: Short name.
        base_relief_m: Std of the large-scale ground undulation.
        base_scale_m: Largest undulation wavelength.
        micro_relief_m: Std of the fine surface texture.
        crust: Crust plates.
        nodules: Nodules and pinnacles.
        ridges: Ridges (None: no ridges).
        slabs: Undercut plates (None: no overhangs).
        drivable_relief_m: Max height range under the rover footprint for mission points.
        fragile_per_100m2: Fragile-crust patches per 100 m^2.
    """

    name: str
    base_relief_m: float
    base_scale_m: float
    micro_relief_m: float
    crust: CrustParams
    nodules: NoduleParams
    ridges: RidgeParams | None
    slabs: SlabParams | None
    drivable_relief_m: float
    fragile_per_100m2: float


SITE_PROFILES: dict[int, SiteProfile] = {
    1: SiteProfile(
        name="benign",
        base_relief_m=0.05,
        base_scale_m=12.0,
        micro_relief_m=0.004,
        crust=CrustParams(
            plate_size_m=4.0, rim_height_m=(0.01, 0.035), rim_width_m=0.08, crack_width_m=0.04,
            crack_depth_m=0.02, tilt=0.004, offset_m=0.008, warp_m=0.4,
        ),
        nodules=NoduleParams(
            density_per_m2=0.04, height_m=(0.04, 0.15), radius_m=(0.15, 0.4),
            cluster_fraction=0.4, cluster_sigma_m=1.0,
        ),
        ridges=None,
        slabs=None,
        drivable_relief_m=0.10,
        fragile_per_100m2=0.15,
    ),
    2: SiteProfile(
        name="rough",
        base_relief_m=0.08,
        base_scale_m=10.0,
        micro_relief_m=0.008,
        crust=CrustParams(
            plate_size_m=2.0, rim_height_m=(0.06, 0.16), rim_width_m=0.09, crack_width_m=0.05,
            crack_depth_m=0.06, tilt=0.02, offset_m=0.03, warp_m=0.3,
        ),
        nodules=NoduleParams(
            density_per_m2=0.7, height_m=(0.2, 0.45), radius_m=(0.25, 0.55),
            pinnacle_fraction=0.25, pinnacle_height_m=(0.35, 0.6), pinnacle_radius_m=(0.12, 0.22),
            cluster_fraction=0.6, cluster_sigma_m=0.9,
        ),
        ridges=None,
        slabs=None,
        drivable_relief_m=0.25,
        fragile_per_100m2=0.25,
    ),
    3: SiteProfile(
        name="ridges",
        base_relief_m=0.06,
        base_scale_m=12.0,
        micro_relief_m=0.006,
        crust=CrustParams(
            plate_size_m=3.0, rim_height_m=(0.02, 0.06), rim_width_m=0.08, crack_width_m=0.04,
            crack_depth_m=0.03, tilt=0.01, offset_m=0.015, warp_m=0.35,
        ),
        nodules=NoduleParams(
            density_per_m2=0.05, height_m=(0.06, 0.22), radius_m=(0.2, 0.45),
            cluster_fraction=0.3,
        ),
        ridges=RidgeParams(
            density_per_m2=1.0 / 32.0, length_m=(3.0, 10.0), height_m=(0.32, 0.75),
            half_width_m=(0.22, 0.5), back_m=(0.25, 0.9),
        ),
        slabs=SlabParams(per_ridge=1.2, length_m=(0.8, 2.0)),
        drivable_relief_m=0.15,
        fragile_per_100m2=0.2,
    ),
}
