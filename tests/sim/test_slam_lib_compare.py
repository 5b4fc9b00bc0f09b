from server.autonomy.rover_spec import DEFAULT_SPEC
from server.sim.sites import generate_site
from server.sim.slam_lib_compare import BACKENDS, compare_odometry


def test_every_backend_runs_on_the_same_drive() -> None:
    site = generate_site(2, seed=0, size_m=16.0)
    out = compare_odometry(site, DEFAULT_SPEC, seconds=2.0, backends=BACKENDS)
    assert out["scans"] == 21 and out["distance_m"] > 0.15
    assert set(out["backends"]) == set(BACKENDS)
    for name, b in out["backends"].items():
        assert b["mean_scan_ms"] > 0.0, name
        assert b["diverged"] or b["max_error_m"] >= 0.0, name
    # The chosen pipeline stays within a few cm over this short drive.
    assert out["backends"]["ours"]["max_error_m"] < 0.05
