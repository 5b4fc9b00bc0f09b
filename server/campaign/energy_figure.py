"""Issue 21's figure: energy per metre by mode and terrain class, learned against assigned.

Left: the learned J/m (eq. 2) of each mode on each terrain class (the class's own estimate
with its 90 % bootstrap interval where the data supports it; a hatched bar where the class
took a coarser class's estimate), beside what the fixed factor assigns: the passive J/m
times 1 and times ``RoverSpec.active_suspension_cost_weight``. Right: the learned ratio
active / passive per class against the assigned factor.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from server.autonomy.energy_model import LEVELS, MODE_NAMES, ModeCostModel


def plot_mode_costs(model: ModeCostModel, active_weight: float, path: Path) -> Path:
    """Write the figure as PNG at ``path``."""
    import matplotlib  # a figure only when asked

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # matplotlib: only when a figure is drawn

    table = model.table()  # (2, 8) J/m
    names = [c.name.replace(" ", "\n") for c in model.classes]
    x = np.arange(len(names))
    ci = {(r["mode"], r["class"]): r["ci90_j_per_m"] for r in model.support
          if r["level"] == LEVELS and r.get("ci90_j_per_m")}
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(14, 5), gridspec_kw={"width_ratios": [2, 1]})
    colours = ("tab:blue", "tab:red")
    for mode, name in enumerate(MODE_NAMES):
        levels = [c.passive_level if mode == 0 else c.active_level for c in model.classes]
        err = np.array([[table[mode, k] - ci[(name, k)][0], ci[(name, k)][1] - table[mode, k]]
                        if (name, k) in ci and levels[k] == LEVELS else [0.0, 0.0]
                        for k in range(len(x))]).T
        bars = ax.bar(x + (mode - 0.5) * 0.38, table[mode] / 1000.0, 0.36, color=colours[mode],
                      yerr=err / 1000.0, capsize=3, label=f"learned {name}")
        for b, lv in zip(bars, levels, strict=True):
            if lv < LEVELS:
                b.set_hatch("//")
                b.set_alpha(0.6)
    base = model.overall_j_per_m[0] / 1000.0
    ax.axhline(base, color="tab:blue", ls="--", lw=1, label="assigned passive (1x overall passive)")
    ax.axhline(base * active_weight, color="tab:red", ls="--", lw=1,
               label=f"assigned active ({active_weight:g}x overall passive)")
    ax.set_xticks(x, names, fontsize=7)
    ax.set_ylabel("energy per metre (kJ/m, eq. 2)")
    ax.set_title("learned by terrain class (hatched: a coarser class's estimate)")
    ax.legend(fontsize=7)
    ratio = table[1] / table[0]
    ax2.bar(x, ratio, 0.6, color="tab:purple", label="learned active / passive")
    ax2.axhline(active_weight, color="k", ls="--", lw=1, label=f"assigned {active_weight:g}x")
    ax2.axhline(1.0, color="grey", lw=0.8)
    ax2.set_xticks(x, [str(c.code) for c in model.classes])
    ax2.set_xlabel("class code (4 slope + 2 rough + nodule)")
    ax2.set_title("cost ratio per class")
    ax2.legend(fontsize=7)
    runs = len(model.provenance.get("runs", []))
    fig.suptitle(f"Mode energy per metre, learned from {runs} runs "
                 f"(commit {str(model.provenance.get('commit', '?'))[:10]})", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
