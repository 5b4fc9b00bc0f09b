"""Report figures: Fig. 4 (site elevation maps with start and goals) and Fig. 5 (per site,
planned vs executed path and wheel-4 contact height of one trial), matplotlib Agg.

Each trial's site is generated from its seed, so Fig. 4 shows, per site, the terrain of
replicate 0 (regenerated with ``generate_site``) with its start, goals and the executed tracks
of the trials that ran on it. Fig. 5 reuses ``server.campaign.mission_figures.plot_mission``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from server.autonomy.path import PlannedPath  # noqa: E402
from server.campaign.mission_figures import plot_mission  # noqa: E402
from server.campaign.trials import TrialRecord  # noqa: E402


def site_elevation(site: Any, resolution_m: float = 0.1) -> np.ndarray:
    """Top-surface heights (nx, ny) in m on a resolution_m grid (x index first).

    Uses the site's heightfield when it carries one, else the highest mesh vertex per cell.
    """
    hf = getattr(site, "heightfield_m", None)
    res = getattr(site, "resolution_m", None)
    if hf is not None and res:
        step = max(1, int(round(resolution_m / float(res))))
        return np.asarray(hf, dtype=float)[::step, ::step]
    n = int(np.ceil(site.size_m / resolution_m)) + 1
    v = np.asarray(site.vertices, dtype=float)
    ij = np.clip((v[:, :2] / resolution_m).round().astype(int), 0, n - 1)
    grid = np.full((n, n), -np.inf)
    np.maximum.at(grid, (ij[:, 0], ij[:, 1]), v[:, 2])
    grid[~np.isfinite(grid)] = np.nan
    return grid


def _figure(rec: TrialRecord) -> dict[str, Any] | None:
    fig = (rec.result or {}).get("figure")
    return fig if isinstance(fig, dict) and fig.get("trace") else None


def _fig4(records: Sequence[TrialRecord], out: Path) -> Path:
    from server.sim.sites import generate_site  # open3d and trimesh: only for figure 4

    sites = sorted({r.trial.site_name for r in records})
    fig, axes = plt.subplots(1, len(sites), figsize=(5.2 * len(sites), 4.8), squeeze=False)
    for ax, name in zip(axes[0], sites, strict=True):
        recs = sorted((r for r in records if r.trial.site_name == name),
                      key=lambda r: (r.trial.replicate, r.trial.trial_id))
        t = recs[0].trial
        site = generate_site(t.site_id, t.seed, t.size_m)
        elev = site_elevation(site)
        im = ax.imshow(elev.T, origin="lower", extent=(0, site.size_m, 0, site.size_m),
                       cmap="terrain", interpolation="nearest")
        fig.colorbar(im, ax=ax, shrink=0.8, label="elevation z_G [m]")
        for r in recs:
            f = _figure(r)
            if r.trial.seed == t.seed and f is not None:
                xyz = np.asarray(f["trace"].get("truth_xyz", []), dtype=float).reshape(-1, 3)
                ax.plot(xyz[:, 0], xyz[:, 1], "-", lw=1.0, alpha=0.9,
                        label=f"{r.trial.cell.split('.', 1)[1]}")
        if site.mission is not None:
            sx, sy, _ = site.mission.start
            ax.plot(sx, sy, "k^", ms=9, label="start")
            g = np.asarray(site.mission.goals, dtype=float).reshape(-1, 2)
            ax.plot(g[:, 0], g[:, 1], "r*", ms=12, label="goals")
            for i, (gx, gy) in enumerate(g):
                ax.annotate(str(i + 1), (gx, gy), textcoords="offset points", xytext=(5, 5),
                            color="r", fontsize=9)
        ax.set_title(f"{name} (site {t.site_id}, seed {t.seed}, {site.size_m:g} m)")
        ax.set_xlabel("x_G [m]")
        ax.set_ylabel("y_G [m]")
        ax.legend(loc="lower left", fontsize=7)
    fig.suptitle("Sites: elevation, start and goals (cf. paper Fig. 4)")
    fig.tight_layout()
    path = out / "fig4_sites.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _pick_fig5(recs: Sequence[TrialRecord]) -> TrialRecord | None:
    with_fig = [r for r in recs if _figure(r) is not None]
    if not with_fig:
        return None
    done = [r for r in with_fig if (r.result or {}).get("status") == "completed"]
    pool = done or with_fig
    return max(pool, key=lambda r: float((r.result or {}).get("distance_m") or 0.0))


def _fig5(records: Sequence[TrialRecord], out: Path) -> tuple[list[Path], list[str]]:
    paths: list[Path] = []
    notes: list[str] = []
    for name in sorted({r.trial.site_name for r in records}):
        rec = _pick_fig5([r for r in records if r.trial.site_name == name])
        if rec is None:
            notes.append(f"Fig. 5: no trial on {name} has a trace (all errors?)")
            continue
        f = _figure(rec)
        assert f is not None
        trace = {k: np.asarray(v, dtype=float) for k, v in f["trace"].items()}
        plans = [PlannedPath.from_dict(p) for p in f.get("plans", [])]
        status = (rec.result or {}).get("status")
        paths += plot_mission(trace, plans, [tuple(g) for g in f.get("goals", [])],
                              out / "fig5" / name, title=f"{rec.trial.trial_id} ({status})")
    return paths, notes


def write_figures(records: Sequence[TrialRecord], out: Path) -> tuple[list[Path], list[str]]:
    """Write fig4_sites.png and fig5/<site>/{path,wheel4_height}.png; returns (paths, notes)."""
    done = [r for r in records if r.state == "done"]
    if not done:
        return [], ["no finished trial: no figures"]
    paths = [_fig4(done, out)]
    more, notes = _fig5(done, out)
    return paths + more, notes
