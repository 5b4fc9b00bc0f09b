import json

from server.cli.main import run


def test_bench_slam_prints_the_metrics(monkeypatch, tmp_path, capsys) -> None:
    monkeypatch.setenv("EUROPA_MAP_CACHE", str(tmp_path))
    code = run(["bench", "slam", "--site", "2", "--size", "16", "--seconds", "4",
                "--length", "8", "--map-resolution", "0.1", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("ate_rmse_m", "odometry_drift_pct", "mean_scan_ms", "reloc_1m_10deg"):
        assert key in out
    assert out["scans"] == 41 and out["distance_m"] > 0.3
    assert out["ate_rmse_m"] < 0.05
    assert out["reloc_1m_10deg"]["accepted"] and not out["reloc_5m_90deg"]["accepted"]
    assert out["final_health"] == "ok"
