"""``rover map build`` and the map bench helpers (small sites, temp folders)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import open3d as o3d
import pytest

from server.autonomy.terrain_map import TerrainMap
from server.cli.bench_map_cmd import _query_rates
from server.cli.main import run


def test_map_build_site_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "m"
    code = run(["map", "build", "--site", "2", "--size", "6", "--out", str(out), "--json"])
    assert code == 0
    s = json.loads(capsys.readouterr().out)
    for key in ("survey_s", "integrate_s", "esdf_s", "total_s", "peak_rss_mb", "observed_fraction"):
        assert s[key] > 0
    assert set(s["voxels"]) == {"free", "occupied", "unobserved"}
    assert s["stations"] >= 4 and s["out_dir"] == str(out)
    assert (out / "terrain_mesh.ply").is_file()
    m = TerrainMap.load(out)
    assert m.metadata["site_id"] == 2 and m.counts() == s["voxels"]


def test_map_build_cloud(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rng = np.random.default_rng(0)
    xy = rng.uniform(0, 2, (20000, 2))
    pts = np.column_stack([xy, 0.05 * xy[:, 0]]).astype(np.float32)
    cloud = tmp_path / "c.pcd"
    o3d.t.io.write_point_cloud(cloud, o3d.t.geometry.PointCloud(o3d.core.Tensor.from_numpy(pts)))
    out = tmp_path / "cm"
    assert run(["map", "build", "--cloud", str(cloud), "--out", str(out), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["points"] == 20000 and s["with_origins"] is False and s["voxels"]["free"] > 0
    assert run(["map", "build", "--cloud", str(cloud), "--origins", "1,1,1.5", "--out", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["with_origins"] is True


def test_map_build_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["map", "build", "--site", "7", "--size", "6", "--out", str(tmp_path)]) == 2
    assert "site id" in capsys.readouterr().err
    blocker = tmp_path / "f"
    blocker.write_text("x")
    assert run(["map", "build", "--site", "1", "--size", "6", "--out", str(blocker / "x")]) == 2
    assert "cannot write" in capsys.readouterr().err
    assert run(["map", "build", "--cloud", str(tmp_path / "none.ply"), "--out", str(tmp_path / "o")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert run(["map", "build", "--site", "1", "--size", "6", "--resolution", "0.001", "--out", str(tmp_path / "o")]) == 2
    assert "GB" in capsys.readouterr().err
    assert run(["map", "build"]) == 2
    assert "--site" in capsys.readouterr().err


def test_query_rates_are_measured() -> None:
    xs = np.arange(60) * 0.05
    m = TerrainMap.from_heightfield(0.1 * np.add.outer(xs, xs), 0.05)
    r = _query_rates(m, 20000, seed=0)
    assert set(r) >= {"distance_uniform_mqps", "distance_near_surface_mqps", "gradient_uniform_mqps"}
    assert all(v > 0 for v in r.values())


def test_bench_map_reports_the_lattice_graph_under_new_keys() -> None:
    from server.autonomy.planner.lattice_seed import LatticeConfig
    from server.autonomy.planner.map_layers import prepare_map_layers
    from server.autonomy.rover_spec import DEFAULT_SPEC
    from server.autonomy.settle import Settler
    from server.cli.bench_map_cmd import _lattice_graph_cost
    from tests.autonomy.planner.test_lattice_seed import _wall_map

    tmap = _wall_map()
    keys = _lattice_graph_cost(tmap, {"map_cpu_s": 2.0, "stand_layer_cpu_s": 0.5, "peak_rss_mb": 100.0})
    _, graph = prepare_map_layers(Settler(tmap, DEFAULT_SPEC))
    assert graph is None  # a map without a cache folder: nothing stored (the bench builds it apart)
    assert keys["lattice_graph_nodes"] > 0 and keys["lattice_graph_edges"] > 0
    # Every node's drive and two turns were checked (minus the drives off the grid).
    assert keys["lattice_graph_nodes"] * 2 < keys["lattice_graph_motions_checked"] <= keys["lattice_graph_nodes"] * 3
    assert keys["lattice_graph_bytes"] >= keys["lattice_graph_nodes"] * 3 * 8
    assert keys["lattice_graph_cpu_over_map_cpu"] == keys["lattice_graph_cpu_s"] / 2.0
    assert keys["planner_layers_cpu_over_map_cpu"] == (keys["lattice_graph_cpu_s"] + 0.5) / 2.0
    assert keys["planner_layers_peak_rss_over_map"] == keys["peak_rss_with_graph_mb"] / 100.0
    assert LatticeConfig().graph.spacing_m == 0.5  # the graph the lattice fallback searches
