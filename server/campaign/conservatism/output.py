"""Write a conservatism run's report files: ``report.md``, ``rows.csv``, ``run.json`` and the
figures (``confusion.png``, ``false_accepts.png``, ``false_rejects.png``).

Each file is written to a temporary name first and then renamed, so a report directory never
holds a half-written file. ``load_run`` reads a written ``run.json`` back (its site regenerated
from its seed for the figures), so a report can be rewritten without driving anything again.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.campaign.conservatism.report import markdown, summarize, write_csv
from server.campaign.conservatism.run import ConservatismRun
from server.campaign.conservatism.sampler import MotionSample
from server.sim.sites import generate_site


def _write_text(path: Path, text: str) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


def write_report(run: ConservatismRun, out_dir: Path, extra_meta: dict[str, Any] | None = None,
                 figures: bool = True) -> dict[str, Any]:
    """Write the report files into ``out_dir`` (created); returns meta + summary + file names.

    Raises:
        InvalidInput: ``out_dir`` exists and is not a directory.
    """
    if out_dir.exists() and not out_dir.is_dir():
        raise InvalidInput(f"--out {out_dir} exists and is not a directory; give a directory")
    out_dir.mkdir(parents=True, exist_ok=True)
    meta = {**run.meta(), **(extra_meta or {})}
    summary = summarize(run.rows)
    files: dict[str, str] = {"csv": write_csv(run.rows, out_dir / "rows.csv").name}
    figs: dict[str, str] = {}
    if figures:
        # matplotlib: only when figures are asked for
        from server.campaign.conservatism.figures import confusion_figure, examples_figure

        figs["confusion"] = confusion_figure(summary, out_dir / "confusion.png").name
        if run.site is not None:
            for cell, name in (("FA", "false_accepts.png"), ("FR", "false_rejects.png")):
                made = examples_figure(run.site, DEFAULT_SPEC, run.rows, cell, out_dir / name)
                if made is not None:
                    figs[cell] = made.name
    _write_text(out_dir / "report.md", markdown(meta, summary, run.rows, figs))
    files["markdown"] = "report.md"
    doc = {"meta": meta, "summary": summary, "figures": figs,
           "samples": [s.to_dict() for s in run.samples], "rows": run.rows}
    _write_text(out_dir / "run.json", json.dumps(doc, indent=1))
    files["json"] = "run.json"
    return {"meta": meta, "summary": summary, "files": files, "figures": figs}


def load_run(run_dir: Path) -> tuple[ConservatismRun, dict[str, Any]]:
    """The run stored in ``run_dir/run.json`` and its stored meta.

    Raises:
        InvalidInput: No readable run.json there.
    """
    path = run_dir / "run.json"
    try:
        doc = json.loads(path.read_text())
        meta = doc["meta"]
    except (OSError, ValueError, KeyError) as exc:
        raise InvalidInput(f"{path} is not a conservatism run.json ({exc}); give the --out folder of a run") from None
    site_id = int(meta["site"])
    # a generated site is regenerated for the example figures; a scenario (site 0) is not
    site = generate_site(site_id, int(meta["site_seed"]), float(meta["size_m"])) if site_id in (1, 2, 3) else None
    run = ConservatismRun(int(meta["site"]), float(meta["size_m"]), str(meta["seeds_kind"]), int(meta["index"]),
                          int(meta["site_seed"]), int(meta["sample_seed"]),
                          [MotionSample.from_dict(d) for d in doc["samples"]], list(doc["rows"]),
                          dict(meta["hazard_fractions"]), list(meta["errors"]), site, None,
                          str(meta.get("start", "level")))  # runs before the settled start set down level
    return run, meta
