"""The study database (SQLite, WAL): participants, sessions (browser connections), rounds
(progress) and UI events. Times are Unix seconds."""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
import threading
import time
from pathlib import Path
from typing import Any

SCHEMA = """
CREATE TABLE IF NOT EXISTS participants (
    id TEXT PRIMARY KEY,
    token_hash TEXT NOT NULL UNIQUE,
    created_at REAL NOT NULL,
    consent_at REAL,
    stage_index INTEGER NOT NULL DEFAULT 0,
    finished_at REAL,
    completion_code TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS sessions (
    id INTEGER PRIMARY KEY,
    participant TEXT NOT NULL REFERENCES participants(id),
    connected_at REAL NOT NULL,
    disconnected_at REAL,
    client TEXT
);
CREATE TABLE IF NOT EXISTS rounds (
    id INTEGER PRIMARY KEY,
    participant TEXT NOT NULL REFERENCES participants(id),
    stage_index INTEGER NOT NULL,
    stage TEXT NOT NULL,
    kitchen TEXT NOT NULL,
    seed INTEGER NOT NULL,
    file TEXT NOT NULL,
    started_at REAL NOT NULL,
    ended_at REAL,
    status TEXT NOT NULL CHECK (status IN ('running', 'complete', 'incomplete')),
    reason TEXT,
    score REAL,
    ticks INTEGER,
    UNIQUE (participant, stage_index)
);
CREATE TABLE IF NOT EXISTS events (
    id INTEGER PRIMARY KEY,
    participant TEXT,
    at REAL NOT NULL,
    kind TEXT NOT NULL,
    detail TEXT
);
CREATE INDEX IF NOT EXISTS events_participant ON events (participant, at);
"""


def token_hash(token: str) -> str:
    """What the database keeps of a session token (SHA-256, hex)."""
    return hashlib.sha256(token.encode("utf-8", "replace")).hexdigest()


class StudyDB:
    """One SQLite file, ``DATA/study.sqlite``; every method commits before it returns."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self._lock = threading.Lock()
        self._con = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
        self._con.row_factory = sqlite3.Row
        self._con.execute("PRAGMA journal_mode=WAL")
        self._con.execute("PRAGMA synchronous=NORMAL")
        self._con.execute("PRAGMA foreign_keys=ON")
        self._con.executescript(SCHEMA)

    def close(self) -> None:
        with self._lock:
            self._con.close()

    def _run(self, sql: str, args: tuple = ()) -> sqlite3.Cursor:
        with self._lock:
            return self._con.execute(sql, args)

    def _all(self, sql: str, args: tuple = ()) -> list[dict[str, Any]]:
        with self._lock:
            return [dict(r) for r in self._con.execute(sql, args).fetchall()]

    # -- participants ----------------------------------------------------------------------
    def add_participant(self, pid: str, token: str, completion_code: str) -> bool:
        """Add a participant; False when the id exists already."""
        try:
            self._run("INSERT INTO participants (id, token_hash, created_at, completion_code) "
                      "VALUES (?, ?, ?, ?)", (pid, token_hash(token), time.time(),
                                              completion_code))
        except sqlite3.IntegrityError:
            return False
        return True

    def participant(self, pid: str) -> dict[str, Any] | None:
        rows = self._all("SELECT * FROM participants WHERE id = ?", (pid,))
        return rows[0] if rows else None

    def participant_by_token(self, token: str) -> dict[str, Any] | None:
        rows = self._all("SELECT * FROM participants WHERE token_hash = ?", (token_hash(token),))
        return rows[0] if rows else None

    def set_consent(self, pid: str) -> None:
        self._run("UPDATE participants SET consent_at = COALESCE(consent_at, ?) WHERE id = ?",
                  (time.time(), pid))

    def set_stage(self, pid: str, stage_index: int, finished: bool) -> None:
        self._run("UPDATE participants SET stage_index = ?, finished_at = ? WHERE id = ?",
                  (stage_index, time.time() if finished else None, pid))

    def participants(self) -> list[dict[str, Any]]:
        return self._all("SELECT id, created_at, consent_at, stage_index, finished_at, "
                         "completion_code FROM participants ORDER BY created_at")

    # -- sessions --------------------------------------------------------------------------
    def open_session(self, pid: str, client: str | None) -> int:
        cur = self._run("INSERT INTO sessions (participant, connected_at, client) "
                        "VALUES (?, ?, ?)", (pid, time.time(), client))
        return int(cur.lastrowid)

    def close_session(self, session_id: int) -> None:
        self._run("UPDATE sessions SET disconnected_at = ? WHERE id = ?",
                  (time.time(), session_id))

    # -- rounds ----------------------------------------------------------------------------
    def start_round(self, pid: str, stage_index: int, stage: str, kitchen: str, seed: int,
                    file: str) -> None:
        self._run("INSERT OR REPLACE INTO rounds (participant, stage_index, stage, kitchen, "
                  "seed, file, started_at, status) VALUES (?, ?, ?, ?, ?, ?, ?, 'running')",
                  (pid, stage_index, stage, kitchen, seed, file, time.time()))

    def end_round(self, pid: str, stage_index: int, status: str, reason: str, score: float,
                  ticks: int, file: str) -> None:
        self._run("UPDATE rounds SET ended_at = ?, status = ?, reason = ?, score = ?, "
                  "ticks = ?, file = ? WHERE participant = ? AND stage_index = ?",
                  (time.time(), status, reason, score, ticks, file, pid, stage_index))

    def rounds(self, pid: str | None = None) -> list[dict[str, Any]]:
        if pid is None:
            return self._all("SELECT * FROM rounds ORDER BY participant, stage_index")
        return self._all("SELECT * FROM rounds WHERE participant = ? ORDER BY stage_index",
                         (pid,))

    def running_rounds(self) -> list[dict[str, Any]]:
        return self._all("SELECT * FROM rounds WHERE status = 'running'")

    # -- events ----------------------------------------------------------------------------
    def log(self, pid: str | None, kind: str, detail: Any = None) -> None:
        """Record a UI event (``detail``: anything JSON can hold)."""
        text = None if detail is None else json.dumps(detail, default=str)[:4000]
        self._run("INSERT INTO events (participant, at, kind, detail) VALUES (?, ?, ?, ?)",
                  (pid, time.time(), kind, text))

    def events(self, pid: str | None = None, kind: str | None = None) -> list[dict[str, Any]]:
        sql, args = "SELECT * FROM events WHERE 1 = 1", []
        if pid is not None:
            sql += " AND participant = ?"
            args.append(pid)
        if kind is not None:
            sql += " AND kind = ?"
            args.append(kind)
        return self._all(sql + " ORDER BY id", tuple(args))

    def backup(self, target: str | os.PathLike) -> None:
        """A consistent copy of the database at ``target``."""
        dst = sqlite3.connect(target)
        try:
            with self._lock:
                self._con.backup(dst)
        finally:
            dst.close()
