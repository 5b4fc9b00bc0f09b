import json

from server.cli.main import run


def test_bench_slam_prints_the_metrics(monkeypatch, tmp_path, capsys) -> None:
    monkeypatch.setenv("EUROPA_MAP_CACHE", str(tmp_path))
    code = run(["bench", "slam", "--site", "2", "--size", "16", "--seconds", "4",
                "--length", "8", "--map-resolution", "0.1", "--drive", "kinematic", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("ate_rmse_m", "odometry_drift_pct", "mean_scan_ms", "reloc_1m_10deg"):
        assert key in out
    assert out["scans"] == 41 and out["distance_m"] > 0.3
    assert out["ate_rmse_m"] < 0.05
    assert out["reloc_1m_10deg"]["accepted"] and not out["reloc_5m_90deg"]["accepted"]
    assert out["final_health"] == "ok"
    assert out["drive"] == "kinematic" and out["frames_without_sweep"] == 0
    prov = out["provenance"]  # commit, date, machine and load (rover report status reads them)
    assert prov["command"].startswith("rover bench slam --site 2")
    assert {"commit", "dirty", "date_utc", "machine", "cpus", "load_1_5_15"} <= set(prov)


def test_bench_slam_drives_the_pybullet_rover_by_default(monkeypatch, tmp_path, capsys) -> None:
    monkeypatch.setenv("EUROPA_MAP_CACHE", str(tmp_path))
    code = run(["bench", "slam", "--site", "1", "--size", "16", "--seconds", "3",
                "--length", "8", "--map-resolution", "0.1", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["drive"] == "pybullet"
    # 20 Hz frames, a sweep on every other one.
    assert 28 <= out["scans"] <= 32 and abs(out["frames_without_sweep"] - out["scans"]) <= 1
    assert out["distance_m"] > 0.15 and out["ate_rmse_m"] < 0.05
    assert out["median_scan_thread_cpu_ms"] > 0.0
    assert out["health_counts"]["lost"] == 0


def test_bench_slam_names_the_drives(monkeypatch, tmp_path, capsys) -> None:
    monkeypatch.setenv("EUROPA_MAP_CACHE", str(tmp_path))
    code = run(["bench", "slam", "--site", "1", "--size", "16", "--seconds", "1",
                "--map-resolution", "0.1", "--drive", "wheels"])
    assert code == 2
    assert "drive must be one of ('pybullet', 'kinematic')" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())  # refused before building a map
