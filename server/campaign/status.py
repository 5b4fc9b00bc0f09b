"""The status page: every stored result with its commit and date, stale ones marked.

``rover report status`` reads stored JSON results (by default every ``*.json`` under
``docs/results/``: a campaign's ``report.json`` or a benchmark's ``--json`` output) and
writes a Markdown page listing, per result, its headline numbers, the kind of its seeds
(``server.autonomy.seeds``), the commit and date it was produced at and whether that is the
current commit. A result not produced at the current commit is **stale**, with its
commit(s); one without a provenance block (results from before provenance existed) is stale
with commit "unknown". A result whose code was a dirty tree is marked so.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from server.autonomy.errors import InvalidInput
from server.campaign.provenance import UNKNOWN, code_commit, utc_now

MAX_HEADLINE = 10
"""Most numbers listed per result when it names no headline of its own."""
SHORT = 10
"""Characters of a commit hash shown."""


@dataclass(frozen=True)
class StatusEntry:
    """One stored result as the status page lists it.

    Attributes:
        name: The file's stem (or its folder's name for a campaign's report.json).
        path: The file read.
        what: "campaign <name>" or "bench <name>" or the file's stem.
        headline: The numbers listed (name -> value).
        seeds_kind: "evaluation", "tuning", "mixed", "none" or "unknown" (not recorded).
        commits: The commits the result was produced at (UNKNOWN without provenance).
        dirty: Some of it ran from a tree with uncommitted changes.
        date_utc: When it was produced (the latest, for several), "" if unknown.
        command: The command that produced it, "" if unknown.
        machine: Host, CPUs and load as recorded, "" if unknown.
    """

    name: str
    path: Path
    what: str
    headline: dict[str, Any]
    seeds_kind: str
    commits: tuple[str, ...]
    dirty: bool = False
    date_utc: str = ""
    command: str = ""
    machine: str = ""
    notes: list[str] = field(default_factory=list)

    def stale(self, head: str) -> bool:
        """Not produced (entirely) at commit ``head``."""
        return head == UNKNOWN or any(c != head for c in self.commits) or not self.commits


def _scalar(v: Any) -> bool:
    return isinstance(v, (int, float, str, bool)) and not (isinstance(v, str) and len(v) > 60)


def _default_headline(d: dict[str, Any]) -> dict[str, Any]:
    """The top-level scalars of a result that names no headline."""
    skip = {"provenance", "bench", "headline", "seeds_kind", "campaign"}
    return {k: v for k, v in d.items() if k not in skip and _scalar(v)}


def read_entry(path: str | Path) -> StatusEntry:
    """The status entry of one stored JSON result.

    Raises:
        InvalidInput: the file is missing, not JSON, or not a JSON object.
    """
    p = Path(path)
    if not p.is_file():
        raise InvalidInput(f"no result file {p}: give stored JSON results (rover ... --json)")
    try:
        d = json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise InvalidInput(f"result {p} is not JSON ({exc}): store the command's --json output") from None
    if not isinstance(d, dict):
        raise InvalidInput(f"result {p} holds a JSON {type(d).__name__}, not an object")
    prov = d.get("provenance") if isinstance(d.get("provenance"), dict) else None
    if "campaign" in d and isinstance(d.get("campaign"), str):
        what = f"campaign {d['campaign']}"
    elif isinstance(d.get("bench"), str):
        what = f"bench {d['bench']}"
    else:
        what = p.stem
    given = d.get("headline")
    headline = dict(given) if isinstance(given, dict) else \
        dict(list(_default_headline(d).items())[:MAX_HEADLINE])
    commits: tuple[str, ...] = (UNKNOWN,)
    dirty, date, command, machine = False, "", "", ""
    if prov is not None:
        raw = prov.get("commits") or [prov.get("commit") or UNKNOWN]
        commits = tuple(sorted({str(c) for c in raw}))
        dirty = bool(prov.get("dirty"))
        date = str(prov.get("date_utc") or "")
        command = str(prov.get("command") or "")
        load = prov.get("load_1_5_15") or []
        machine = f"{prov.get('machine', '?')}, {prov.get('cpus', '?')} CPUs" + (
            f", load {load[0]:.1f}" if load else "")
    name = p.parent.name if p.name == "report.json" else p.stem
    return StatusEntry(name=name, path=p, what=what, headline=headline,
                       seeds_kind=str(d.get("seeds_kind") or "unknown"), commits=commits,
                       dirty=dirty, date_utc=date, command=command, machine=machine)


def result_files(paths: Iterable[str | Path]) -> list[Path]:
    """The JSON files named or held (not recursively) by ``paths``, sorted per folder.

    Raises:
        InvalidInput: a path that does not exist.
    """
    out: list[Path] = []
    for raw in paths:
        p = Path(raw)
        if p.is_dir():
            out += sorted(p.glob("*.json"))
        elif p.is_file():
            out.append(p)
        else:
            raise InvalidInput(f"{p} is neither a result file nor a folder of them")
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return "-" if not math.isfinite(v) else f"{v:.4g}"
    return str(v)


def _state(e: StatusEntry, head: str) -> str:
    if e.commits == (UNKNOWN,):
        return "**stale** (no provenance: commit unknown)"
    if e.stale(head):
        return "**stale** (at " + ", ".join(c[:SHORT] for c in e.commits) + ")"
    return "current" + (" (dirty tree)" if e.dirty else "")


def status_markdown(entries: Sequence[StatusEntry], head: str, date_utc: str) -> str:
    """The status page (Markdown) of ``entries`` against commit ``head``."""
    current = sum(not e.stale(head) for e in entries)
    lines = [
        "# Status: stored results", "",
        f"Written by `rover report status` at commit {head[:SHORT]} on {date_utc}. "
        f"{len(entries)} results, {current} produced at this commit, "
        f"{len(entries) - current} stale. Only results on evaluation seeds "
        "(`server/autonomy/seeds.py`) at the current commit are evaluation results.", "",
        "| Result | Numbers | Seeds | Commit | Date (UTC) | State |",
        "|---|---|---|---|---|---|",
    ]
    for e in entries:
        nums = "; ".join(f"{k}: {_fmt(v)}" for k, v in e.headline.items()) or "-"
        commits = ", ".join(c[:SHORT] for c in e.commits)
        lines.append(f"| {e.what} (`{e.path.as_posix()}`) | {nums} | {e.seeds_kind} "
                     f"| {commits} | {e.date_utc or '?'} | {_state(e, head)} |")
    lines.append("")
    with_cmd = [e for e in entries if e.command]
    if with_cmd:
        lines += ["## Commands", ""]
        lines += [f"- {e.name}: `{e.command}` ({e.machine})" for e in with_cmd]
        lines.append("")
    return "\n".join(lines)


def write_status(paths: Iterable[str | Path], out: str | Path,
                 head: str | None = None) -> tuple[Path, list[StatusEntry]]:
    """Read the results under ``paths`` and write the status page to ``out``.

    Args:
        paths: Result files or folders of them.
        out: The Markdown file written (its folder is created).
        head: The commit to compare with (default: this checkout's HEAD).

    Raises:
        InvalidInput: no result found, or a bad result file.
    """
    files = result_files(paths)
    if not files:
        raise InvalidInput("no JSON results found: store a command's --json output (e.g. "
                           "`rover bench mission ... > docs/results/loop.json`) or a "
                           "campaign's report.json there")
    entries = [read_entry(f) for f in files]
    head = head if head is not None else code_commit()[0]
    o = Path(out)
    o.parent.mkdir(parents=True, exist_ok=True)
    tmp = o.with_suffix(o.suffix + ".tmp")
    tmp.write_text(status_markdown(entries, head, utc_now()))
    tmp.replace(o)
    return o, entries
