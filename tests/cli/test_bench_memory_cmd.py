import numpy as np

from server.autonomy.transforms import Pose
from server.cli.bench_memory_cmd import goal_loop, log_counts, rss_growth
from server.mission.run_log import RunLog


def test_the_goal_loop_returns_to_the_start_each_lap() -> None:
    loop = goal_loop((1.0, 2.0), [(5.0, 5.0), (9.0, 1.0)], laps=3)
    assert loop == [(5.0, 5.0), (9.0, 1.0), (1.0, 2.0)] * 3


def test_growth_is_measured_from_the_10th_minute() -> None:
    samples = [{"sim_s": t, "rss_mb": 500.0 + 0.1 * t} for t in range(0, 1801, 300)]
    g = rss_growth(samples)
    assert g["rss_at_10min_mb"] == 560.0 and g["rss_end_mb"] == 680.0
    assert abs(g["growth_pct_10min_to_end"] - 100.0 * 120.0 / 560.0) < 1e-9
    assert rss_growth(samples[:2])["growth_pct_10min_to_end"] is None


def test_log_counts_checks_the_telemetry_channel(tmp_path) -> None:
    with RunLog(tmp_path / "run.mcap") as log:
        for k in range(7):
            log.telemetry(0.5 * k, {"t_s": 0.5 * k})
            log.pose(0.5 * k, Pose(0.0, 0.0, 0.0), Pose(0.0, 0.0, 0.0))
        log.lidar(1.0, np.zeros((10, 3)))
    c = log_counts(tmp_path / "run.mcap", 7)
    assert c["complete"] and c["messages"]["/telemetry"] == 7
    assert c["messages"]["/rover/truth"] == 7 and c["messages"]["/lidar"] == 1
    assert not log_counts(tmp_path / "run.mcap", 8)["complete"]
