"""The coordinator's durable state in SQLite: the fleet's members from their first join, a
snapshot at every sync, each acknowledged upload (with the agent's position after it)
before its acknowledgement, each epoch's cut once decided, the agents declared lost when
they are, and at the end of the run its final stops (before the Finish events go out) and
each report before its acknowledgement.

A coordinator killed at any moment and restarted on the same file resumes from the last
snapshot with every acknowledged upload: no acknowledged sample is lost, every member
keeps its slot, a lost agent's replacement starts from its last acknowledged upload, and
an agent declared lost stays lost.
Killed at the end of the run, it sends the same Finish to the agents whose report it has
not stored and takes the stored reports as received: agents that have exited are not
needed.

Schema changes only add tables (``CREATE TABLE IF NOT EXISTS``), meta keys or optional
keys of the snapshot's log, so the files of older versions load: one without the end
tables simply has no end stored, one without the ``lost`` meta key no loss since its last
snapshot, one whose log has no ``server_triggers`` no mod-UCRL2 trigger before it.
"""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path
from typing import overload

import msgspec
import numpy as np

from actorrl.runtime import messages as msg


class StateStore:
    """One SQLite file; every write is its own committed transaction."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.db = sqlite3.connect(self.path, isolation_level=None)
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute("PRAGMA synchronous=FULL")
        self.db.executescript(
            """
            CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
            CREATE TABLE IF NOT EXISTS snapshot (
                id INTEGER PRIMARY KEY CHECK (id = 1), epoch INTEGER NOT NULL,
                total INTEGER NOT NULL, transitions BLOB NOT NULL, reward_sums BLOB NOT NULL,
                log TEXT NOT NULL);
            CREATE TABLE IF NOT EXISTS uploads (
                agent INTEGER NOT NULL, epoch INTEGER NOT NULL, steps INTEGER NOT NULL,
                message BLOB NOT NULL, PRIMARY KEY (agent, epoch));
            CREATE TABLE IF NOT EXISTS cuts (epoch INTEGER PRIMARY KEY, stops TEXT NOT NULL);
            CREATE TABLE IF NOT EXISTS members (agent INTEGER PRIMARY KEY, key TEXT NOT NULL);
            CREATE TABLE IF NOT EXISTS positions (
                agent INTEGER PRIMARY KEY, state BLOB NOT NULL);
            CREATE TABLE IF NOT EXISTS ends (
                epoch INTEGER PRIMARY KEY, stops TEXT NOT NULL, lost TEXT NOT NULL);
            CREATE TABLE IF NOT EXISTS reports (agent INTEGER PRIMARY KEY, message BLOB NOT NULL);
            """
        )

    def close(self) -> None:
        self.db.close()

    # -- meta ----------------------------------------------------------------------------------
    @overload
    def get(self, key: str) -> str | None: ...
    @overload
    def get(self, key: str, default: str) -> str: ...

    def get(self, key: str, default: str | None = None) -> str | None:
        row = self.db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return default if row is None else row[0]

    def put(self, key: str, value: str) -> None:
        self.db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, value))

    # -- losses --------------------------------------------------------------------------------
    def save_lost(self, lost: list[dict]) -> None:
        """Every agent declared lost so far (``{"agent", "epoch"}`` entries, in order): the
        snapshot's list may be older."""
        self.put("lost", json.dumps(lost))

    def lost(self) -> list[dict]:
        return json.loads(self.get("lost", "[]"))

    # -- snapshot ------------------------------------------------------------------------------
    def save_snapshot(self, epoch: int, total: int, transitions: np.ndarray,
                      reward_sums: np.ndarray, log: dict) -> None:
        """The state right after the sync that started ``epoch`` (older uploads go)."""
        with self.db:
            self.db.execute("BEGIN")
            self.db.execute(
                "INSERT OR REPLACE INTO snapshot VALUES (1, ?, ?, ?, ?, ?)",
                (epoch, total, transitions.astype(np.int64).tobytes(),
                 reward_sums.astype(np.float64).tobytes(), json.dumps(log)),
            )
            self.db.execute("DELETE FROM uploads WHERE epoch < ?", (epoch,))
            self.db.execute("DELETE FROM cuts WHERE epoch < ?", (epoch,))
            self.db.execute("DELETE FROM ends WHERE epoch < ?", (epoch,))

    def snapshot(self, n_states: int, n_actions: int) -> dict | None:
        row = self.db.execute(
            "SELECT epoch, total, transitions, reward_sums, log FROM snapshot").fetchone()
        if row is None:
            return None
        epoch, total, transitions, reward_sums, log = row
        return {
            "epoch": epoch, "total": total,
            "transitions": np.frombuffer(transitions, dtype=np.int64)
            .reshape(n_states, n_actions, n_states).copy(),
            "reward_sums": np.frombuffer(reward_sums).reshape(n_states, n_actions).copy(),
            "log": json.loads(log),
        }

    # -- uploads and cuts ----------------------------------------------------------------------
    def save_upload(self, counts: msg.Counts, state: msg.AgentState | None = None) -> bool:
        """Persist an upload and the agent's position after it, in one transaction; False
        if this (agent, epoch) was already acknowledged."""
        try:
            with self.db:
                self.db.execute("BEGIN")
                self.db.execute("INSERT INTO uploads VALUES (?, ?, ?, ?)",
                                (counts.agent, counts.epoch, counts.steps, msg.encode(counts)))
                if state is not None:
                    self.db.execute("INSERT OR REPLACE INTO positions VALUES (?, ?)",
                                    (counts.agent, msgspec.json.encode(state)))
        except sqlite3.IntegrityError:
            return False
        return True

    def has_upload(self, agent: int, epoch: int) -> bool:
        return self.db.execute("SELECT 1 FROM uploads WHERE agent = ? AND epoch = ?",
                               (agent, epoch)).fetchone() is not None

    def positions(self) -> dict[int, msg.AgentState]:
        """Each agent's position after its last acknowledged upload."""
        rows = self.db.execute("SELECT agent, state FROM positions").fetchall()
        return {agent: msgspec.json.decode(state, type=msg.AgentState)
                for agent, state in rows}

    # -- members -------------------------------------------------------------------------------
    def save_member(self, agent: int, key: str) -> None:
        """Agent ``agent``'s slot is held by the process with ``key`` (a join, a takeover)."""
        self.db.execute("INSERT OR REPLACE INTO members VALUES (?, ?)", (agent, key))

    def members(self) -> dict[int, str]:
        return dict(self.db.execute("SELECT agent, key FROM members").fetchall())

    def uploads(self, epoch: int) -> list[msg.Counts]:
        rows = self.db.execute("SELECT message FROM uploads WHERE epoch = ? ORDER BY agent",
                               (epoch,)).fetchall()
        return [_counts(row[0]) for row in rows]

    def acknowledged_samples(self) -> int:
        """Samples in the snapshot plus those of acknowledged uploads not synced yet."""
        snap = self.db.execute("SELECT epoch, total FROM snapshot").fetchone()
        if snap is None:
            return 0
        pending = self.db.execute("SELECT COALESCE(SUM(steps), 0) FROM uploads WHERE epoch = ?",
                                  (snap[0],)).fetchone()[0]
        return int(snap[1] + pending)

    def save_cut(self, epoch: int, stops: dict[int, float]) -> None:
        self.db.execute("INSERT OR REPLACE INTO cuts VALUES (?, ?)",
                        (epoch, json.dumps({str(k): v for k, v in stops.items()})))

    def cut(self, epoch: int) -> dict[int, float] | None:
        row = self.db.execute("SELECT stops FROM cuts WHERE epoch = ?", (epoch,)).fetchone()
        return None if row is None else {int(k): v for k, v in json.loads(row[0]).items()}

    # -- the end of the run --------------------------------------------------------------------
    def save_end(self, epoch: int, stops: dict[int, float], lost: list[dict]) -> None:
        """The run ends in ``epoch``: each live agent's final stop (what its Finish
        carries) and the agents lost so far (the snapshot's list may be older)."""
        self.db.execute("INSERT OR REPLACE INTO ends VALUES (?, ?, ?)",
                        (epoch, json.dumps({str(k): v for k, v in stops.items()}),
                         json.dumps(lost)))

    def end(self, epoch: int) -> dict | None:
        """``{"stops": {agent: stop}, "lost": [...]}`` if the run ended in ``epoch``."""
        row = self.db.execute("SELECT stops, lost FROM ends WHERE epoch = ?",
                              (epoch,)).fetchone()
        if row is None:
            return None
        return {"stops": {int(k): v for k, v in json.loads(row[0]).items()},
                "lost": json.loads(row[1])}

    def save_report(self, report: msg.Report) -> bool:
        """Persist an agent's final report; False if it was already stored."""
        try:
            self.db.execute("INSERT INTO reports VALUES (?, ?)",
                            (report.agent, msg.encode(report)))
        except sqlite3.IntegrityError:
            return False
        return True

    def reports(self) -> list[msg.Report]:
        """The acknowledged reports, by agent."""
        rows = self.db.execute("SELECT message FROM reports ORDER BY agent").fetchall()
        return [_report(row[0]) for row in rows]


def _report(data: bytes) -> msg.Report:
    message = msg.decode(data)
    if not isinstance(message, msg.Report):
        raise ValueError(f"the reports table holds a {type(message).__name__} message")
    return message


def _counts(data: bytes) -> msg.Counts:
    """A stored upload: a :class:`~actorrl.runtime.messages.Counts` message."""
    message = msg.decode(data)
    if not isinstance(message, msg.Counts):
        raise ValueError(f"the uploads table holds a {type(message).__name__} message")
    return message
