"""SQLite store of a campaign's finished trials, so a rerun skips what is done.

One database file per output folder (``<out>/campaign.sqlite``). Each finished trial (a
result or an error) is one row, committed as soon as it arrives, so killing the campaign
loses at most the trials that were running. Results are stored as JSON text.
"""

from __future__ import annotations

import json
import sqlite3
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from server.autonomy.errors import CampaignStoreMismatch
from server.campaign.trials import TrialConfig, TrialRecord

_SCHEMA = """
CREATE TABLE IF NOT EXISTS campaign (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS trials (
    trial_id TEXT PRIMARY KEY,
    cell TEXT NOT NULL,
    replicate INTEGER NOT NULL,
    seed INTEGER NOT NULL,
    fingerprint TEXT NOT NULL,
    config_json TEXT NOT NULL,
    state TEXT NOT NULL CHECK (state IN ('done', 'error')),
    result_json TEXT,
    error TEXT,
    log_tail TEXT NOT NULL DEFAULT '',
    wall_s REAL NOT NULL,
    backend TEXT NOT NULL,
    finished_unix_s REAL NOT NULL
);
"""

DB_NAME = "campaign.sqlite"


class CampaignStore:
    """The trials table of one campaign output folder.

    Args:
        path: The database file, or a folder (then ``<folder>/campaign.sqlite``).
    """

    def __init__(self, path: str | Path) -> None:
        p = Path(path)
        if p.is_dir() or not p.suffix:
            p.mkdir(parents=True, exist_ok=True)
            p = p / DB_NAME
        self.path = p
        self._db = sqlite3.connect(str(p))
        self._db.executescript(_SCHEMA)
        self._db.commit()

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> CampaignStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- campaign metadata -------------------------------------------------------------
    def put_meta(self, key: str, value: Any) -> None:
        """Store a JSON-able value under ``key`` (e.g. the spec)."""
        self._db.execute(
            "INSERT OR REPLACE INTO campaign (key, value) VALUES (?, ?)", (key, json.dumps(value))
        )
        self._db.commit()

    def get_meta(self, key: str) -> Any | None:
        row = self._db.execute("SELECT value FROM campaign WHERE key = ?", (key,)).fetchone()
        return None if row is None else json.loads(row[0])

    # -- trials --------------------------------------------------------------------------
    def check_compatible(self, trials: Iterable[TrialConfig]) -> None:
        """Raise CampaignStoreMismatch if a stored trial id now has a different configuration."""
        stored = dict(self._db.execute("SELECT trial_id, fingerprint FROM trials").fetchall())
        for t in trials:
            fp = stored.get(t.trial_id)
            if fp is not None and fp != t.fingerprint():
                raise CampaignStoreMismatch(
                    f"{self.path} holds trial {t.trial_id!r} run with a different configuration "
                    f"(seed, site or settings changed); use a new --out folder or delete it"
                )

    def finished_ids(self, include_errors: bool = True) -> set[str]:
        """Ids of stored trials (results, and errors unless include_errors is False)."""
        q = "SELECT trial_id FROM trials" + ("" if include_errors else " WHERE state = 'done'")
        return {r[0] for r in self._db.execute(q).fetchall()}

    def record(self, rec: TrialRecord) -> None:
        """Store (or replace) one finished trial and commit."""
        t = rec.trial
        self._db.execute(
            "INSERT OR REPLACE INTO trials (trial_id, cell, replicate, seed, fingerprint, "
            "config_json, state, result_json, error, log_tail, wall_s, backend, finished_unix_s) "
            "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (
                t.trial_id,
                t.cell,
                t.replicate,
                t.seed,
                t.fingerprint(),
                json.dumps(t.to_dict()),
                rec.state,
                None if rec.result is None else json.dumps(rec.result),
                rec.error,
                rec.log_tail,
                rec.wall_s,
                rec.backend,
                time.time(),
            ),
        )
        self._db.commit()

    def records(self) -> list[TrialRecord]:
        """Every stored trial, in cell then replicate order."""
        rows = self._db.execute(
            "SELECT config_json, state, result_json, error, log_tail, wall_s, backend "
            "FROM trials ORDER BY cell, replicate"
        ).fetchall()
        return [
            TrialRecord(
                trial=TrialConfig.from_dict(json.loads(cfg)),
                state=state,
                result=None if res is None else json.loads(res),
                error=err,
                log_tail=log,
                wall_s=float(wall),
                backend=backend,
            )
            for cfg, state, res, err, log, wall, backend in rows
        ]
