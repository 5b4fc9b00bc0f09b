"""``rover plan`` on a saved map: JSON output, figure, and typed errors as exit code 2."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from server.autonomy.path import PlannedPath
from server.autonomy.terrain_map import TerrainMap
from server.cli.main import run


@pytest.fixture(scope="module")
def map_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    h = np.zeros((141, 141))
    h[60:80, 60:80] = 0.9  # a 1 m block in the middle of a 7 m field
    d = tmp_path_factory.mktemp("plan") / "map"
    TerrainMap.from_heightfield(h, 0.05).save(d)
    return d


def test_plan_prints_a_path_json_and_writes_the_figure(map_dir: Path, tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    fig = tmp_path / "plan.png"
    code = run(["plan", "--map", str(map_dir), "--start", "1.2,3.5,0", "--goal", "5.8,3.5",
                "--planner", "rrtconnect", "--time", "1", "--figure", str(fig), "--json"])
    assert code == 0
    path = PlannedPath.from_dict(json.loads(capsys.readouterr().out))
    assert path.status == "exact" and path.planner == "rrtconnect"
    assert fig.stat().st_size > 10_000
    # The block is in the way: the path goes round it, never over its 0.9 m top.
    z_contacts = np.stack([p.contacts_world for p in path.poses])[..., 2]
    assert z_contacts.max() < 0.5


def test_bad_pose_and_outside_goal_exit_with_code_2(map_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["plan", "--map", str(map_dir), "--start", "1,2", "--goal", "5,5"]) == 2
    assert "x,y,yaw" in capsys.readouterr().err
    assert run(["plan", "--map", str(map_dir), "--start", "1.2,3.5,0", "--goal", "50,5", "--time", "0.5"]) == 2
    assert "outside the map" in capsys.readouterr().err


def test_a_goal_inside_a_keep_out_exits_2_with_the_nearest_reachable_point(
        map_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import re

    # --lattice-fallback builds the map's lattice graph once and stores it with the map files.
    assert run(["plan", "--map", str(map_dir), "--start", "1.2,3.5,0", "--goal", "5.8,3.5",
                "--time", "1", "--lattice-fallback", "--stop-at-first", "--json"]) == 0
    capsys.readouterr()
    assert list(map_dir.glob("lattice_graph_*.npz"))
    code = run(["plan", "--map", str(map_dir), "--start", "1.2,3.5,0", "--goal", "5.8,3.5",
                "--keep-out", "5.8,3.5,0.4", "--time", "1"])
    assert code == 2
    err = capsys.readouterr().err
    assert "inside the keep-out at (5.80, 3.50), radius 0.40 m" in err, err
    m = re.search(r"nearest reachable point is \((-?[\d.]+), (-?[\d.]+), yaw", err)
    assert m is not None, err
    point = f"{m.group(1)},{m.group(2)}"
    assert run(["plan", "--map", str(map_dir), "--start", "1.2,3.5,0", "--goal", point,
                "--keep-out", "5.8,3.5,0.4", "--time", "1", "--stop-at-first", "--lattice-fallback",
                "--json"]) == 0
    assert PlannedPath.from_dict(json.loads(capsys.readouterr().out)).status == "exact"
    assert run(["plan", "--map", str(map_dir), "--start", "1.2,3.5,0", "--goal", "5,5",
                "--keep-out", "5,5"]) == 2
    assert "x,y,radius" in capsys.readouterr().err
