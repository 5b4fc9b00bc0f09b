"""Tests of ``rover site show|export`` (server/cli/site_cmd.py)."""

from __future__ import annotations

import json

from server.cli.main import run
from server.sim.sites import load_site_mesh


def test_site_show_json(capsys):
    assert run(["site", "show", "--site", "3", "--size", "12", "--seed", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["site_id"] == 3 and out["seed"] == 1 and out["size_m"] == 12.0
    assert out["stats"]["n_ridges"] >= 1 and "height_histogram" in out["stats"]


def test_site_show_text_and_bad_site(capsys):
    assert run(["site", "show", "--site", "1", "--size", "8"]) == 0
    assert "nodule_density_per_m2" in capsys.readouterr().out
    assert run(["site", "show", "--site", "7"]) == 2
    assert "unknown site id 7" in capsys.readouterr().err


def test_site_export(tmp_path, capsys):
    out = tmp_path / "s.ply"
    assert run(["site", "export", "--site", "2", "--size", "6", "--out", str(out)]) == 0
    info = json.loads(capsys.readouterr().out)
    v, t = load_site_mesh(out)
    assert len(v) == info["n_vertices"] == 121 * 121 and len(t) == info["n_triangles"]
    assert run(["site", "export", "--site", "2", "--size", "6", "--out", str(tmp_path / "no" / "s.ply")]) == 2


def test_bench_sites_json(capsys):
    assert run(["bench", "sites", "--size", "6", "--runs", "1", "--sites", "1", "3"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["site1"]["n_vertices"] == 121 * 121 and out["site3"]["wall_s_median"] > 0
    assert run(["bench", "sites", "--size", "6", "--runs", "0"]) == 2
