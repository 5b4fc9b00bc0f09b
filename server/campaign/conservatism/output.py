"""Write a conservatism run's report files: ``report.md``, ``rows.csv``, ``run.json`` and the
figures (``confusion.png``, ``false_accepts.png``, ``false_rejects.png``).

Each file is written to a temporary name first and then renamed, so a report directory never
holds a half-written file.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.campaign.conservatism.report import markdown, summarize, write_csv
from server.campaign.conservatism.run import ConservatismRun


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
