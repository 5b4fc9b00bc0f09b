"""SQLite persistence of missions, plans, metrics and events (stdlib ``sqlite3``).

Every write is one transaction: a mission's final status, its metrics, its events and its
report land together or not at all. While a mission runs, its telemetry samples (the track),
live events and re-plans are appended as they arrive (:class:`server.api.recorder.Recorder`
commits them in batches), so a killed server keeps all but the last moment of a run. Opening
a store whose previous server died marks every mission that was running or queued as
``interrupted``, with the partial record its samples give. One server per database: a
second one is refused (:class:`StoreLocked`). Times are UNIX seconds (float).
"""

from __future__ import annotations

import fcntl
import json
import math
import os
import sqlite3
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from server.autonomy.errors import EuropaNavError

ACTIVE_STATUSES = ("queued", "running")
LIVE_PLAN = '{"source": "live"}'  # request_json of a plan recorded while its mission ran
PARTIAL_METRICS = ("distance_m", "energy_kj_per_m", "failures", "recoveries")
FINAL_STATUSES = ("completed", "failed", "cancelled", "error", "interrupted")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS missions (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    status TEXT NOT NULL,
    site_id INTEGER NOT NULL,
    created_s REAL NOT NULL,
    started_s REAL,
    finished_s REAL,
    request_json TEXT NOT NULL,
    detail TEXT NOT NULL DEFAULT '',
    failure_class TEXT,
    report_json TEXT
);
CREATE TABLE IF NOT EXISTS plans (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    mission_id INTEGER REFERENCES missions(id),
    created_s REAL NOT NULL,
    status TEXT NOT NULL,
    request_json TEXT NOT NULL,
    path_json TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS metrics (
    mission_id INTEGER NOT NULL REFERENCES missions(id),
    name TEXT NOT NULL,
    value REAL,
    PRIMARY KEY (mission_id, name)
);
CREATE TABLE IF NOT EXISTS events (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    mission_id INTEGER NOT NULL REFERENCES missions(id),
    wall_s REAL NOT NULL,
    kind TEXT NOT NULL,
    data_json TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS campaigns (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    state TEXT NOT NULL,
    created_s REAL NOT NULL,
    finished_s REAL,
    spec_json TEXT NOT NULL,
    total INTEGER NOT NULL,
    out_dir TEXT,
    detail TEXT NOT NULL DEFAULT ''
);
CREATE TABLE IF NOT EXISTS samples (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    mission_id INTEGER NOT NULL REFERENCES missions(id),
    wall_s REAL NOT NULL,
    t_s REAL,
    x REAL,
    y REAL,
    z REAL,
    data_json TEXT NOT NULL
);
CREATE INDEX IF NOT EXISTS events_by_mission ON events(mission_id);
CREATE INDEX IF NOT EXISTS samples_by_mission ON samples(mission_id);
CREATE INDEX IF NOT EXISTS plans_by_mission ON plans(mission_id);
"""


def json_safe(value: Any) -> Any:
    """Copy ``value`` with non-finite floats replaced by None (strict JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if hasattr(value, "tolist") and callable(value.tolist):  # numpy scalar or array
        return json_safe(value.tolist())
    return value


def wire(message: Any) -> Any:
    """A message (``to_dict``: Telemetry, PlannedPath, ...) as strict JSON, or None."""
    return None if message is None else json_safe(message.to_dict())


def _dumps(value: Any) -> str:
    return json.dumps(json_safe(value), allow_nan=False, default=str)


class StoreLocked(EuropaNavError):
    """Another server holds the database (it would mark that server's missions interrupted)."""


class _InstanceLock:
    """An exclusive ``flock`` on ``<db>.lock`` for the store's lifetime (freed by the OS when
    the process dies, even by ``kill -9``)."""

    def __init__(self, db: Path) -> None:
        self.path = db.with_name(db.name + ".lock")
        self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.pread(self._fd, 32, 0).decode(errors="replace").strip() or "?"
            os.close(self._fd)
            raise StoreLocked(
                f"another rover server (pid {holder}) is using the database {db.name}; stop "
                "it, or give this one its own file with ROVER_DB_PATH") from None
        os.ftruncate(self._fd, 0)
        os.pwrite(self._fd, str(os.getpid()).encode(), 0)

    def release(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)  # closing drops the flock
            self._fd = -1


class Store:
    """The server's history in one SQLite file (WAL mode).

    Args:
        path: Database file; its folder is created. ``:memory:`` is not supported (the
            point is to survive a restart).
    Raises:
        StoreLocked: another live server (or Store) has the same file open.
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._instance = _InstanceLock(self.path)
        self._lock = threading.Lock()
        self._conn = sqlite3.connect(
            str(self.path), check_same_thread=False, timeout=10.0, isolation_level=None
        )
        self._conn.row_factory = sqlite3.Row
        with self._lock:
            self._conn.execute("PRAGMA journal_mode=WAL")
            self._conn.execute("PRAGMA foreign_keys=ON")
            self._conn.executescript(_SCHEMA)
        self.interrupted_ids = self._mark_interrupted()

    @contextmanager
    def _tx(self) -> Iterator[sqlite3.Connection]:
        """One transaction: committed on success, rolled back on any exception.

        A failed BEGIN raises as itself (there is nothing to roll back, and a ROLLBACK would
        replace the real error with "no transaction is active").
        """
        with self._lock:
            self._conn.execute("BEGIN IMMEDIATE")
            try:
                yield self._conn
                self._conn.execute("COMMIT")
            except BaseException:
                self._conn.execute("ROLLBACK")
                raise

    def _mark_interrupted(self) -> list[int]:
        now = time.time()
        with self._tx() as c:
            ids = [int(r["id"]) for r in c.execute(
                "SELECT id FROM missions WHERE status IN (?, ?)", ACTIVE_STATUSES)]
            for mid in ids:
                detail = "the server stopped while this mission was queued or running"
                last = c.execute("SELECT t_s, data_json, (SELECT COUNT(*) FROM samples WHERE "
                                 "mission_id=?) AS n FROM samples WHERE mission_id=? ORDER BY "
                                 "id DESC LIMIT 1", (mid, mid)).fetchone()
                if last is not None:
                    detail += (f"; partial record: {last['n']} telemetry samples up to "
                               f"t={last['t_s']:.1f} s")
                    tel = json.loads(last["data_json"])
                    partial = {k: tel.get(k) for k in PARTIAL_METRICS}
                    partial["sim_s"] = last["t_s"]
                    self._write_metrics(c, mid, partial)
                c.execute(
                    "UPDATE missions SET status='interrupted', finished_s=?, detail=? WHERE id=?",
                    (now, detail, mid),
                )
                c.execute(
                    "INSERT INTO events (mission_id, wall_s, kind, data_json) VALUES (?,?,?,?)",
                    (mid, now, "interrupted", _dumps({"reason": "server restart"})),
                )
            c.execute("UPDATE campaigns SET state='interrupted', finished_s=?, detail=? "
                      "WHERE state='running'",
                      (now, "the server stopped while it ran; start it again to resume"))
        return ids

    def close(self) -> None:
        with self._lock:
            self._conn.close()
        self._instance.release()

    # ---- the live record of a running mission -------------------------------------------
    def append_records(self, samples: list[tuple[Any, ...]], events: list[tuple[Any, ...]],
                       plans: list[tuple[int, float, dict[str, Any]]]) -> None:
        """Append telemetry samples, events and plans of running missions in one transaction.

        Args:
            samples: (mission_id, wall_s, t_s, x, y, z, telemetry dict) each.
            events: (mission_id, wall_s, kind, data dict) each.
            plans: (mission_id, wall_s, PlannedPath dict) each.
        """
        if not (samples or events or plans):
            return
        with self._tx() as c:
            c.executemany("INSERT INTO samples (mission_id, wall_s, t_s, x, y, z, data_json) "
                          "VALUES (?,?,?,?,?,?,?)",
                          [(*row[:6], _dumps(row[6])) for row in samples])
            c.executemany("INSERT INTO events (mission_id, wall_s, kind, data_json) "
                          "VALUES (?,?,?,?)", [(*row[:3], _dumps(row[3])) for row in events])
            c.executemany("INSERT INTO plans (mission_id, created_s, status, request_json, "
                          "path_json) VALUES (?,?,?,?,?)",
                          [(mid, t, str(p.get("status", "")), LIVE_PLAN, _dumps(p))
                           for mid, t, p in plans])

    def track(self, mission_id: int) -> list[dict[str, Any]]:
        """The executed track as recorded live: ``{t_s, x, y, z}`` per telemetry sample."""
        with self._lock:
            rows = self._conn.execute(
                "SELECT t_s, x, y, z FROM samples WHERE mission_id=? AND x IS NOT NULL "
                "ORDER BY id", (mission_id,)).fetchall()
        return [{"t_s": r["t_s"], "x": r["x"], "y": r["y"], "z": r["z"]} for r in rows]

    def sample_count(self, mission_id: int) -> int:
        with self._lock:
            row = self._conn.execute("SELECT COUNT(*) AS n FROM samples WHERE mission_id=?",
                                     (mission_id,)).fetchone()
        return int(row["n"])

    # ---- missions -------------------------------------------------------------------------
    def create_mission(self, site_id: int, request: dict[str, Any], status: str = "queued") -> int:
        """Insert a new mission and its ``created`` event; returns its id."""
        now = time.time()
        with self._tx() as c:
            cur = c.execute(
                "INSERT INTO missions (status, site_id, created_s, request_json) VALUES (?,?,?,?)",
                (status, site_id, now, _dumps(request)),
            )
            mid = int(cur.lastrowid or 0)
            c.execute(
                "INSERT INTO events (mission_id, wall_s, kind, data_json) VALUES (?,?,?,?)",
                (mid, now, "created", _dumps({"status": status})),
            )
        return mid

    def set_status(self, mission_id: int, status: str, detail: str = "") -> None:
        """Move a mission to ``status`` (``running`` also stamps the start time)."""
        now = time.time()
        with self._tx() as c:
            if status == "running":
                c.execute("UPDATE missions SET status=?, started_s=?, detail=? WHERE id=?",
                          (status, now, detail, mission_id))
            else:
                c.execute("UPDATE missions SET status=?, detail=? WHERE id=?",
                          (status, detail, mission_id))
            c.execute(
                "INSERT INTO events (mission_id, wall_s, kind, data_json) VALUES (?,?,?,?)",
                (mission_id, now, status, _dumps({"detail": detail})),
            )

    def finish_mission(
        self,
        mission_id: int,
        status: str,
        detail: str,
        metrics: dict[str, Any],
        events: list[dict[str, Any]],
        plans: list[dict[str, Any]],
        report: dict[str, Any] | None,
        failure_class: str | None = None,
    ) -> None:
        """Write a mission's outcome (status, metrics, events, plans, report) atomically."""
        if status not in FINAL_STATUSES:
            raise ValueError(f"{status!r} is not a final mission status {FINAL_STATUSES}")
        now = time.time()
        with self._tx() as c:
            c.execute(
                "UPDATE missions SET status=?, finished_s=?, detail=?, failure_class=?, "
                "report_json=? WHERE id=?",
                (status, now, detail, failure_class,
                 None if report is None else _dumps(report), mission_id),
            )
            self._write_metrics(c, mission_id, metrics)
            if plans:  # the report's list is complete: it replaces the live-recorded plans
                c.execute("DELETE FROM plans WHERE mission_id=? AND request_json=?",
                          (mission_id, LIVE_PLAN))
            for ev in events:
                c.execute(
                    "INSERT INTO events (mission_id, wall_s, kind, data_json) VALUES (?,?,?,?)",
                    (mission_id, now, str(ev.get("kind", "event")), _dumps(ev)),
                )
            for path in plans:
                c.execute(
                    "INSERT INTO plans (mission_id, created_s, status, request_json, path_json) "
                    "VALUES (?,?,?,?,?)",
                    (mission_id, now, str(path.get("status", "")), "{}", _dumps(path)),
                )
            c.execute(
                "INSERT INTO events (mission_id, wall_s, kind, data_json) VALUES (?,?,?,?)",
                (mission_id, now, status, _dumps({"detail": detail})),
            )

    @staticmethod
    def _write_metrics(c: sqlite3.Connection, mission_id: int, metrics: dict[str, Any]) -> None:
        for name, value in metrics.items():
            if isinstance(value, bool) or not isinstance(value, int | float):
                continue
            v = float(value)
            c.execute("INSERT OR REPLACE INTO metrics (mission_id, name, value) VALUES (?,?,?)",
                      (mission_id, name, v if math.isfinite(v) else None))

    def get_mission(self, mission_id: int) -> dict[str, Any] | None:
        """A mission row with its request and metrics (no report), or None."""
        with self._lock:
            row = self._conn.execute(
                "SELECT id, status, site_id, created_s, started_s, finished_s, request_json, "
                "detail, failure_class, report_json IS NOT NULL AS has_report "
                "FROM missions WHERE id=?", (mission_id,)).fetchone()
            if row is None:
                return None
            metrics = self._metrics(mission_id)
        return self._mission_dict(row, metrics)

    def list_missions(self, limit: int = 100, offset: int = 0) -> list[dict[str, Any]]:
        """Missions, newest first, with their metrics."""
        with self._lock:
            rows = self._conn.execute(
                "SELECT id, status, site_id, created_s, started_s, finished_s, request_json, "
                "detail, failure_class, report_json IS NOT NULL AS has_report "
                "FROM missions ORDER BY id DESC LIMIT ? OFFSET ?", (limit, offset)).fetchall()
            out = [self._mission_dict(r, self._metrics(int(r["id"]))) for r in rows]
        return out

    def active_missions(self) -> list[int]:
        with self._lock:
            rows = self._conn.execute(
                "SELECT id FROM missions WHERE status IN (?, ?) ORDER BY id", ACTIVE_STATUSES)
            return [int(r["id"]) for r in rows]

    def report(self, mission_id: int) -> dict[str, Any] | None:
        with self._lock:
            row = self._conn.execute(
                "SELECT report_json FROM missions WHERE id=?", (mission_id,)).fetchone()
        if row is None or row["report_json"] is None:
            return None
        return dict(json.loads(row["report_json"]))

    def events(self, mission_id: int) -> list[dict[str, Any]]:
        with self._lock:
            rows = self._conn.execute(
                "SELECT wall_s, kind, data_json FROM events WHERE mission_id=? ORDER BY id",
                (mission_id,)).fetchall()
        return [{"wall_s": r["wall_s"], "kind": r["kind"], "data": json.loads(r["data_json"])}
                for r in rows]

    def _metrics(self, mission_id: int) -> dict[str, float | None]:
        rows = self._conn.execute(
            "SELECT name, value FROM metrics WHERE mission_id=? ORDER BY name", (mission_id,))
        return {r["name"]: r["value"] for r in rows}

    @staticmethod
    def _mission_dict(row: sqlite3.Row, metrics: dict[str, float | None]) -> dict[str, Any]:
        return {
            "id": int(row["id"]),
            "status": row["status"],
            "site_id": int(row["site_id"]),
            "created_s": row["created_s"],
            "started_s": row["started_s"],
            "finished_s": row["finished_s"],
            "request": json.loads(row["request_json"]),
            "detail": row["detail"],
            "failure_class": row["failure_class"],
            "has_report": bool(row["has_report"]),
            "metrics": metrics,
        }

    # ---- campaigns ------------------------------------------------------------------------
    def create_campaign(self, spec: dict[str, Any], total: int) -> int:
        with self._tx() as c:
            cur = c.execute("INSERT INTO campaigns (state, created_s, spec_json, total) "
                            "VALUES ('created', ?, ?, ?)", (time.time(), _dumps(spec), total))
            return int(cur.lastrowid or 0)

    def update_campaign(self, cid: int, state: str, out_dir: str | None = None,
                        detail: str = "") -> None:
        finished = time.time() if state in ("finished", "failed") else None
        with self._tx() as c:
            c.execute("UPDATE campaigns SET state=?, out_dir=COALESCE(?, out_dir), detail=?, "
                      "finished_s=COALESCE(?, finished_s) WHERE id=?",
                      (state, out_dir, detail, finished, cid))

    def get_campaign(self, cid: int) -> dict[str, Any] | None:
        with self._lock:
            row = self._conn.execute("SELECT * FROM campaigns WHERE id=?", (cid,)).fetchone()
        return None if row is None else self._campaign_dict(row)

    def list_campaigns(self) -> list[dict[str, Any]]:
        with self._lock:
            rows = self._conn.execute("SELECT * FROM campaigns ORDER BY id DESC").fetchall()
        return [self._campaign_dict(r) for r in rows]

    @staticmethod
    def _campaign_dict(row: sqlite3.Row) -> dict[str, Any]:
        spec = json.loads(row["spec_json"])
        return {"id": int(row["id"]), "state": row["state"], "name": spec.get("name", ""),
                "created_s": row["created_s"], "finished_s": row["finished_s"],
                "total": int(row["total"]), "out_dir": row["out_dir"], "detail": row["detail"],
                "spec": spec}

    # ---- plans ----------------------------------------------------------------------------
    def save_plan(self, request: dict[str, Any], path: dict[str, Any],
                  mission_id: int | None = None) -> int:
        """Store one planned path with the request that produced it; returns its id."""
        with self._tx() as c:
            cur = c.execute(
                "INSERT INTO plans (mission_id, created_s, status, request_json, path_json) "
                "VALUES (?,?,?,?,?)",
                (mission_id, time.time(), str(path.get("status", "")), _dumps(request),
                 _dumps(path)),
            )
            return int(cur.lastrowid or 0)

    def get_plan(self, plan_id: int) -> dict[str, Any] | None:
        with self._lock:
            row = self._conn.execute(
                "SELECT id, mission_id, created_s, status, request_json, path_json FROM plans "
                "WHERE id=?", (plan_id,)).fetchone()
        if row is None:
            return None
        return {"id": int(row["id"]), "mission_id": row["mission_id"],
                "created_s": row["created_s"], "status": row["status"],
                "request": json.loads(row["request_json"]), "path": json.loads(row["path_json"])}
