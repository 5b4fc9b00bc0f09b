import numpy as np

from server.autonomy.path import Mode, PathPose, PlannedPath
from server.autonomy.transforms import Pose
from server.campaign.mission_figures import plot_mission


def test_plot_mission_writes_both_figures(tmp_path) -> None:
    xs = np.linspace(0.0, 5.0, 20)
    poses = [PathPose(Pose(x, 0.0, 0.7), Mode.ACTIVE if x > 2 else Mode.PASSIVE, 0.6, 0.9,
                      np.zeros((4, 3))) for x in xs]
    plan = PlannedPath(poses, "exact", "abitstar", 5.0, 5.0, 0.1, 0.5)
    m = 50
    truth = np.stack([np.linspace(0, 5, m), 0.05 * np.sin(np.linspace(0, 6, m)), np.full(m, 0.7)], 1)
    trace = {"truth_xyz": truth, "estimate_xyz": truth + 0.01,
             "contacts": np.zeros((m, 4, 3)), "planned_wheel4_z": np.full(m, 0.01)}
    files = plot_mission(trace, [plan], [(5.0, 0.0)], tmp_path / "figs", title="site 1")
    assert [f.name for f in files] == ["path.png", "wheel4_height.png"]
    assert all(f.stat().st_size > 10_000 for f in files)
